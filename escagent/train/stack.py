"""The packaged model run in two parts for training, and the loss and choice metrics at the reply.

The lower decoder layers are frozen and see no adapter, so their output for an example is computed
once and kept on disk (:class:`LowerCache`); a training step runs only the top layers
(:class:`Stack`), and the 262k-vocabulary head only at the reply positions (:func:`batch_loss`).
:func:`evaluate` and :func:`baselines` give the held-out numbers of ``metrics.json``.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from .examples import Encoded, FitError, batches


class Stack:
    """The decoder of the loaded model run in two parts: the frozen lower layers and the top."""

    def __init__(self, model: Any, top_layers: int) -> None:
        self.causal = model
        self.text = model.model
        self.config = self.text.config
        self.layers = self.config.num_hidden_layers
        if not 1 <= top_layers < self.layers:
            raise FitError(f"top_layers must be 1..{self.layers - 1}, got {top_layers}")
        self.split = self.layers - top_layers

    def _run(self, hidden: Any, mask: Any, lo: int, hi: int) -> Any:
        import torch
        from transformers.masking_utils import (
            create_causal_mask,
            create_sliding_window_causal_mask,
        )

        positions = torch.arange(hidden.shape[1]).unsqueeze(0)
        kwargs = {
            "config": self.config,
            "inputs_embeds": hidden,
            "attention_mask": mask,
            "cache": None,
            "position_ids": positions,
        }
        masks = {
            "full_attention": create_causal_mask(**kwargs),
            "sliding_attention": create_sliding_window_causal_mask(**kwargs),
        }
        kinds = self.config.layer_types
        rotary = {t: self.text.rotary_emb(hidden, positions, t) for t in set(kinds[lo:hi])}
        for i in range(lo, hi):
            hidden = self.text.layers[i](
                hidden,
                attention_mask=masks[kinds[i]],
                position_embeddings=rotary[kinds[i]],
                position_ids=positions,
                cache=None,
            )
        return hidden

    def lower(self, ids: list[int]) -> Any:
        """The frozen layers' output for one sequence, ``[1, T, H]`` (no gradients)."""
        import torch

        with torch.no_grad():
            hidden = self.text.embed_tokens(torch.tensor([ids]))
            return self._run(hidden, None, 0, self.split)

    def lower_from(self, hidden: Any, start: int) -> Any:
        """The frozen layers' output, ``[1, T, H]``, from the output ``[1, T, H]`` of the first
        ``start`` layers (a deeper run's cache): only layers ``start`` to the split are run."""
        import torch

        if not 0 < start <= self.split:
            raise ValueError(f"start must be 1..{self.split}, got {start}")
        with torch.no_grad():
            return self._run(hidden, None, start, self.split)

    def top_logits(self, hidden: Any, mask: Any, positions: Any) -> Any:
        """Logits at ``positions`` (``[N, 2]`` batch/position pairs) after the top layers.

        The last layer runs at the asked positions only (:meth:`layer_at`): nothing above it
        reads its other outputs, and its keys and values, the one part every position feeds,
        are cheap. The same numbers as :meth:`top_logits_full`, without the last layer's
        feed-forward over the whole prompt (most of a top-1 step's cost on long prompts)."""
        import torch

        last = self.layers - 1
        if self.split < last:
            hidden = self._run(hidden, mask, self.split, last)
        lengths = mask.sum(dim=1) if mask is not None else [hidden.shape[1]] * hidden.shape[0]
        pieces, order = [], []
        for b in sorted({int(x) for x in positions[:, 0]}):
            rows = (positions[:, 0] == b).nonzero().squeeze(1)
            length = int(lengths[b])
            pieces.append(self.layer_at(last, hidden[b, :length], positions[rows, 1]))
            order.append(rows)
        picked = torch.cat(pieces)[torch.argsort(torch.cat(order))]
        return self._head(self.text.norm(picked))

    def top_logits_full(self, hidden: Any, mask: Any, positions: Any) -> Any:
        """:meth:`top_logits` computed the plain way, every position through every top layer
        (the reference the fast path is tested and benchmarked against)."""
        out = self.text.norm(self._run(hidden, mask, self.split, self.layers))
        return self._head(out[positions[:, 0], positions[:, 1]])

    def layer_at(self, index: int, hidden: Any, at: Any) -> Any:
        """Decoder layer ``index``'s output ``[R, H]`` at the positions ``at`` (``[R]``) of one
        sequence whose input is ``hidden`` ``[T, H]``: keys and values at every position,
        queries, attention, the feed-forward and both residuals at ``at`` only. Gemma 3's layer
        written out (pre- and post-norms around each branch, per-head query and key norms,
        rotary positions, a causal and, on local layers, sliding-window mask)."""
        import torch
        from transformers.models.gemma3.modeling_gemma3 import apply_rotary_pos_emb

        layer = self.text.layers[index]
        attn = layer.self_attn
        kind = self.config.layer_types[index]
        length, width = hidden.shape[0], attn.head_dim
        cos, sin = self.text.rotary_emb(hidden.unsqueeze(0), torch.arange(length)[None], kind)
        x = layer.input_layernorm(hidden)
        keys = attn.k_norm(attn.k_proj(x).view(1, length, -1, width).transpose(1, 2))
        values = attn.v_proj(x).view(1, length, -1, width).transpose(1, 2)
        queries = attn.q_norm(attn.q_proj(x[at]).view(1, len(at), -1, width).transpose(1, 2))
        keys = apply_rotary_pos_emb(keys, keys, cos, sin)[0]
        queries = apply_rotary_pos_emb(queries, queries, cos[:, at], sin[:, at])[0]
        groups = attn.num_key_value_groups  # each key/value head serves this many query heads
        keys = keys.repeat_interleave(groups, dim=1)
        values = values.repeat_interleave(groups, dim=1)
        scores = torch.matmul(queries, keys.transpose(2, 3)) * attn.scaling
        cap = attn.attn_logit_softcapping
        if cap:
            scores = torch.tanh(scores / cap) * cap
        seen = torch.arange(length)[None, :] <= at[:, None]
        if kind == "sliding_attention":
            seen &= torch.arange(length)[None, :] > at[:, None] - self.config.sliding_window
        scores = scores.masked_fill(~seen, torch.finfo(scores.dtype).min)
        weights = torch.softmax(scores, dim=-1, dtype=torch.float32).to(queries.dtype)
        mixed = torch.matmul(weights, values).transpose(1, 2).reshape(len(at), -1)
        out = hidden[at] + layer.post_attention_layernorm(attn.o_proj(mixed))
        fed = layer.post_feedforward_layernorm(layer.mlp(layer.pre_feedforward_layernorm(out)))
        return out + fed

    def _head(self, picked: Any) -> Any:
        """The vocabulary logits of final-norm hidden states ``[N, H]``."""
        logits = self.causal.lm_head(picked)
        cap = getattr(self.config, "final_logit_softcapping", None)
        if cap:
            import torch

            logits = torch.tanh(logits / cap) * cap
        return logits


def lower_tag(model_config: str, split: int) -> str:
    """The name prefix of cached outputs of the first ``split`` layers of the model whose
    config (JSON text) is ``model_config``."""
    return hashlib.sha256(f"{model_config}:{split}".encode()).hexdigest()[:12]


def lower_file(folder: Path, tag: str, key: str) -> Path:
    """Where the cached output (tag :func:`lower_tag`) of the example ``key`` is kept."""
    return folder / f"{tag}-{key}.pt"


class LowerCache:
    """The frozen layers' outputs, one file per example (``OUT/lower``), so a resumed run and
    every epoch after the first skip them.

    A run with fewer adapted layers (a higher split) starts from the cached outputs of a run
    with more (a lower split) when the folder holds them, e.g. hard-linked in with ``cp -al
    OTHER/lower OUT/lower``: only the layers between the two splits are run, a few of the 18
    instead of all below the split. The result is the same computation, layer by layer."""

    def __init__(self, folder: Path, stack: Stack, model_config: str) -> None:
        self.folder = folder
        self.stack = stack
        self.tag = lower_tag(model_config, stack.split)
        # deepest first: the fewest layers to run
        self.below = [(s, lower_tag(model_config, s)) for s in range(stack.split - 1, 0, -1)]
        folder.mkdir(parents=True, exist_ok=True)

    def _load(self, path: Path) -> Any:
        import torch

        if not path.is_file():
            return None
        try:
            return torch.load(path, weights_only=True)
        except (OSError, RuntimeError, EOFError):
            path.unlink(missing_ok=True)  # a file cut by a kill: compute it again
            return None

    def get(self, item: Encoded) -> Any:
        import torch

        key = item.key()
        path = lower_file(self.folder, self.tag, key)
        hidden = self._load(path)
        if hidden is not None:
            return hidden
        for split, tag in self.below:
            deeper = self._load(lower_file(self.folder, tag, key))
            if deeper is not None:
                hidden = self.stack.lower_from(deeper.unsqueeze(0), split)[0]
                break
        else:
            hidden = self.stack.lower(item.prompt + item.reply[:-1])[0]
        partial = path.with_suffix(".part")
        torch.save(hidden, partial)
        partial.replace(path)
        return hidden


def loss_tokens(item: Encoded, loss: str = "reply") -> range:
    """The indices of ``item.reply`` whose tokens carry the loss: ``reply`` every reply token;
    ``choice`` the chosen number's digits and the token that ends the number (what tells 1 from
    10-12), so a step applies the 262k-word head at two or three positions per decision instead
    of the whole reply (the reasoning line is then not learned)."""
    if loss == "reply":
        return range(len(item.reply))
    if loss == "choice":
        return range(item.choice_at, item.choice_at + len(str(item.choice)) + 1)
    raise FitError(f"unknown loss {loss!r}: reply or choice")


def batch_loss(
    stack: Stack,
    cache: LowerCache,
    items: Sequence[Encoded],
    choice_weight: float = 1.0,
    loss: str = "reply",
) -> tuple[Any, int, Any, float]:
    """(weighted mean loss, target tokens, logits ``[B, 2, V]`` at the chosen number's first
    digit and the token after it, plain mean loss) of a batch, over the reply tokens
    :func:`loss_tokens` picks. A token's weight is its example's ``weight``, times
    ``choice_weight`` for the chosen number's tokens."""
    import torch

    hiddens = [cache.get(item) for item in items]
    width = max(h.shape[0] for h in hiddens)
    dim = hiddens[0].shape[1]
    batch = torch.zeros(len(items), width, dim)
    mask = torch.zeros(len(items), width, dtype=torch.long)
    pairs: list[tuple[int, int]] = []
    targets: list[int] = []
    weights: list[float] = []
    choice_rows: list[list[int]] = []
    for b, (item, hidden) in enumerate(zip(items, hiddens, strict=True)):
        batch[b, : hidden.shape[0]] = hidden
        mask[b, : hidden.shape[0]] = 1
        start = len(item.prompt) - 1  # the position predicting the first reply token
        digits = range(item.choice_at, item.choice_at + len(str(item.choice)))
        for j in loss_tokens(item, loss):
            if j == item.choice_at:  # the first digit, and what follows it (always a target)
                choice_rows.append([len(targets), len(targets) + 1])
            pairs.append((b, start + j))
            targets.append(item.reply[j])
            weights.append(item.weight * (choice_weight if j in digits else 1.0))
    logits = stack.top_logits(batch, mask, torch.tensor(pairs))
    each = torch.nn.functional.cross_entropy(logits, torch.tensor(targets), reduction="none")
    w = torch.tensor(weights)
    total = (each * w).sum() / w.sum()
    plain = float(each.detach().mean())
    return total, len(targets), logits[torch.tensor(choice_rows)].detach(), plain


def predicted_choices(
    logits: Any, items: Sequence[Encoded], digits: dict[str, int], ends: Sequence[int]
) -> list[int]:
    """The number grammar-constrained greedy decoding writes, teacher forced (menus have at
    most 99 options): the most likely first digit among the menu's numbers' first digits; if
    that is the expert's, the most likely of "a digit continuing a menu number" and "the
    number ends" (the token after the expert's first digit is exactly that position). When
    the first digit differs from the expert's, its continuation is not computed and the
    shortest menu number with that digit is reported (a miss either way)."""
    out = []
    for (first_row, next_row), item in zip(logits, items, strict=True):
        numbers = [str(n) for n in range(1, item.options + 1)]
        first = max(sorted({n[0] for n in numbers}), key=lambda d: float(first_row[digits[d]]))
        expert = str(item.choice)
        if first != expert[0]:
            out.append(min(int(n) for n in numbers if n[0] == first))
            continue
        longer = sorted({n[1] for n in numbers if n[0] == first and len(n) > 1})
        scores = {d: float(next_row[digits[d]]) for d in longer}
        if first in numbers:
            scores[""] = max(float(next_row[t]) for t in ends)
        if not scores:
            out.append(int(first))
            continue
        out.append(int(first + max(scores, key=lambda d: scores[d])))
    return out


class Eval(BaseModel):
    """Held-out numbers of one evaluation: loss, how often the grammar-greedy (teacher-forced)
    number is the expert's, how often it is 1, and the accuracy within each data condition."""

    loss: float
    choice_accuracy: float
    picks_one: float
    accuracy_by_condition: dict[str, float] = {}


def scored(
    stack: Stack,
    cache: LowerCache,
    items: Sequence[Encoded],
    digits: dict[str, int],
    ends: Sequence[int],
    batch: int,
) -> tuple[list[int], float]:
    """(the grammar-greedy, teacher-forced number of each of ``items``, in their order; the mean
    reply-token loss over all of them), batched by length, without gradients."""
    import torch

    total, tokens = 0.0, 0
    picks: dict[int, int] = {}
    with torch.no_grad():
        for group in batches(items, batch):
            chosen = [items[i] for i in group]
            _, n, choice_logits, plain = batch_loss(stack, cache, chosen)
            total += plain * n
            tokens += n
            picks.update(
                zip(group, predicted_choices(choice_logits, chosen, digits, ends), strict=True)
            )
    return [picks[i] for i in range(len(items))], total / tokens


def evaluate(
    stack: Stack,
    cache: LowerCache,
    items: Sequence[Encoded],
    digits: dict[str, int],
    ends: Sequence[int],
    batch: int,
) -> Eval | None:
    """The held-out numbers over ``items`` (None without items)."""
    if not items:
        return None
    picks, loss = scored(stack, cache, items, digits, ends, batch)
    hits = [p == e.choice for p, e in zip(picks, items, strict=True)]
    by_condition: dict[str, list[bool]] = {}
    for hit, item in zip(hits, items, strict=True):
        by_condition.setdefault(item.condition, []).append(hit)
    return Eval(
        loss=loss,
        choice_accuracy=sum(hits) / len(hits),
        picks_one=sum(p == 1 for p in picks) / len(picks),
        accuracy_by_condition={c: sum(h) / len(h) for c, h in sorted(by_condition.items())},
    )


def baselines(items: Sequence[Encoded], train: Sequence[Encoded]) -> dict[str, float]:
    """What choosing without reading the prompt scores on the held-out decisions: always option
    1, always the training data's most frequent number, always the held-out decisions' own most
    frequent number (an upper bound for any constant answer), and a uniform random choice
    (expected). Beside them, what copying the option the [Safe experiment] advice names scores
    (option 1 where it names none), and how often it names one: a model that only learned to
    copy the advice passes on the explorer's decision, not its own."""
    if not items:
        return {}
    held = Counter(e.choice for e in items)
    common = Counter(e.choice for e in train).most_common(1)[0][0]
    return {
        "always_1": held[1] / len(items),
        "train_majority": held[common] / len(items),
        "train_majority_number": float(common),
        "heldout_majority": held.most_common(1)[0][1] / len(items),
        "uniform_random": sum(1 / e.options for e in items) / len(items),
        **_advice_rates(items),
    }


def _advice_rates(items: Sequence[Encoded]) -> dict[str, float]:
    """``follow_advice`` (the advised option, else 1, is the expert's) and ``advice_named``."""
    follow = sum(e.choice == (e.advised or 1) for e in items)
    return {
        "follow_advice": follow / len(items),
        "advice_named": sum(e.advised is not None for e in items) / len(items),
    }


def condition_baselines(
    items: Sequence[Encoded], train: Sequence[Encoded]
) -> dict[str, dict[str, float]]:
    """Per data condition: its held-out decisions and :func:`baselines` on them (conditions with
    advice and without it score differently)."""
    groups: dict[str, list[Encoded]] = {}
    for item in items:
        groups.setdefault(item.condition, []).append(item)
    return {
        condition: {"decisions": float(len(group)), **baselines(group, train)}
        for condition, group in sorted(groups.items())
    }
