"""``train fit --input-scaled``: LoRA A steps slowed on large input features, checked on a small
torch model with a peft LoRA (no Gemma needed)."""

from __future__ import annotations

from typing import Any

import peft
import pytest
import torch

from escagent.train.precondition import ColumnScales


class Tiny(torch.nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.proj = torch.nn.Linear(6, 3, bias=False)

    def forward(self, x: Any) -> Any:
        return self.proj(x)


def _inputs() -> Any:
    x = torch.randn(64, 6, generator=torch.Generator().manual_seed(0))
    x[:, 2] = 300.0 + x[:, 2]  # one huge, nearly constant feature, as in Gemma's residual
    x[:, 4] *= 0.01  # one tiny feature: never sped up
    return x


def _lora() -> Any:
    torch.manual_seed(0)
    config = peft.LoraConfig(r=2, lora_alpha=2, target_modules=["proj"], init_lora_weights=False)
    return peft.get_peft_model(Tiny(), config)


def test_large_features_are_slowed_and_none_is_sped_up() -> None:
    model, x = _lora(), _inputs()
    scales = ColumnScales.measure(model, lambda batch: model(torch.stack(batch)), list(x))
    [(weight, scale)] = scales.pairs
    assert weight.shape == (2, 6) and scale.shape == (6,)
    rms = x.square().mean(0).sqrt()
    expected = (rms.median() / rms).clamp(max=1.0)
    assert torch.allclose(scale, expected)
    assert scale[2] < 0.01 and scale[4] == 1.0 and scale.max() == 1.0
    assert scales.smallest() == pytest.approx(float(scale[2]))


def test_the_scaled_step_is_adamw_on_the_rescaled_weights() -> None:
    """AdamW on A with each column's change times s equals AdamW on A' = A / s, mapped back."""
    x, target = _inputs(), torch.randn(64, 3, generator=torch.Generator().manual_seed(1))
    model = _lora()
    scales = ColumnScales.measure(model, lambda batch: model(torch.stack(batch)), list(x))
    [(weight, scale)] = scales.pairs
    base = model.base_model.model.proj.base_layer.weight.detach()
    b_weight = model.base_model.model.proj.lora_B["default"].weight
    start_a, start_b = weight.detach().clone(), b_weight.detach().clone()
    optimiser = torch.optim.AdamW([weight, b_weight], lr=1e-2, weight_decay=0.0, eps=1e-12)
    for _ in range(5):
        torch.nn.functional.mse_loss(model(x), target).backward()
        scales.step(optimiser)
        optimiser.zero_grad()

    a_prime = (start_a / scale).requires_grad_()  # A = A' * s column-wise
    b_ref = start_b.clone().requires_grad_()
    reference = torch.optim.AdamW([a_prime, b_ref], lr=1e-2, weight_decay=0.0, eps=1e-12)
    for _ in range(5):
        out = x @ base.T + x @ (a_prime * scale).T @ b_ref.T  # alpha / r = 1
        torch.nn.functional.mse_loss(out, target).backward()
        reference.step()
        reference.zero_grad()
    assert torch.allclose(weight.detach(), (a_prime * scale).detach(), atol=1e-5, rtol=1e-4)
    assert torch.allclose(b_weight.detach(), b_ref.detach(), atol=1e-5, rtol=1e-4)
