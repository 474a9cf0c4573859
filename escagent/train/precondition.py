"""LoRA A steps scaled by the size of each input feature (``train fit --input-scaled``).

Why: at the top of Gemma 3 270M the residual stream is dominated by a handful of features (at the
position that writes the chosen number, one of 640 holds about 92% of the energy before the
layer's input norm and 66% after it). AdamW moves every entry of LoRA's A by about the learning
rate whatever its input, so the columns of those few features move A's output hundreds of times
more than the rest: the adapter's output swings with a near-constant input while the small
features that vary from prompt to prompt barely count. A linear probe on the same inputs shows it
(AdamW at 1e-3, 300 full-batch steps: 0.76 of its training decisions fitted on the raw features,
0.96 with each feature divided by its size).

The fix changes the optimiser's step, not the model: after each AdamW step, the change of A's
column ``j`` is multiplied by ``min(1, median_k(rms_k) / rms_j)``, ``rms`` the feature's root mean
square over some training inputs of that projection, measured on the base model (adapter off, so a
resumed run measures the same). With AdamW without weight decay (as ``fit`` runs it) that is
AdamW on ``A' = A S^-1``, ``S`` the diagonal of the factors: AdamW's step is unchanged by a
diagonal rescaling of the gradient, so the step on ``A'`` is the step on ``A``, and ``A = A' S``
moves by it times ``S``. Large features are slowed, none is sped up, and the adapter stays a
plain LoRA: peft and llama.cpp read it as before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from .examples import Encoded

#: training inputs whose features are measured (the first of the run's step order)
MEASURED = 32


class ColumnScales:
    """Per LoRA A weight, the factor of each input column's step."""

    def __init__(self, pairs: list[tuple[Any, Any]]) -> None:
        self.pairs = pairs  # (lora_A weight [r, in], scale [in])

    @classmethod
    def measure(
        cls,
        peft_model: Any,
        run_batch: Callable[[Sequence[Encoded]], Any],
        items: Sequence[Encoded],
    ) -> ColumnScales:
        """Measure every LoRA projection's input features while ``run_batch`` runs ``items``
        (no gradients) and return the column factors."""
        import torch
        from peft.tuners.lora import LoraLayer

        sums: dict[str, Any] = {}
        counts: dict[str, int] = {}
        weights: dict[str, Any] = {}
        hooks = []

        def hook_for(name: str) -> Callable[..., None]:
            def record(module: Any, args: tuple[Any, ...]) -> None:
                x = args[0].detach().reshape(-1, args[0].shape[-1])
                sums[name] = sums.get(name, 0) + x.square().sum(0)
                counts[name] = counts.get(name, 0) + x.shape[0]

            return record

        for name, module in peft_model.named_modules():
            if isinstance(module, LoraLayer) and "default" in getattr(module, "lora_A", {}):
                layer: Any = module  # a torch module too (peft's type does not say so)
                weights[name] = layer.lora_A["default"].weight
                hooks.append(layer.register_forward_pre_hook(hook_for(name)))
        try:
            with torch.no_grad():
                for start in range(0, len(items), 4):
                    run_batch(items[start : start + 4])
        finally:
            for handle in hooks:
                handle.remove()
        pairs = []
        for name, weight in weights.items():
            if name not in sums:
                continue  # a projection the batches never reached: its step is left alone
            rms = (sums[name] / counts[name]).sqrt()
            scale = (rms.median() / rms.clamp_min(1e-12)).clamp(max=1.0)
            pairs.append((weight, scale))
        return cls(pairs)

    def step(self, optimiser: Any) -> None:
        """``optimiser.step()`` with each A column's change multiplied by its factor."""
        import torch

        before = [weight.detach().clone() for weight, _ in self.pairs]
        optimiser.step()
        with torch.no_grad():
            for (weight, scale), old in zip(self.pairs, before, strict=True):
                weight.copy_(old + (weight - old) * scale[None, :])

    def smallest(self) -> float:
        """The smallest factor of any column (how much the largest feature is slowed)."""
        return min((float(scale.min()) for _, scale in self.pairs), default=1.0)
