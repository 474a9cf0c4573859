"""The two-part model of :mod:`escagent.train.stack` on the real packaged Gemma: the frozen
layers' cache, and a cache of a run with more adapted layers extended instead of recomputed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from escagent.train.examples import Encoded, encode
from escagent.train.stack import LowerCache, Stack, lower_tag
from escagent.types import TrainExample

pytestmark = pytest.mark.slow


def _example() -> TrainExample:
    return TrainExample(
        messages=[
            {"role": "system", "content": "Choose an option."},
            {"role": "user", "content": "[Options]\n1) walk right\n2) walk left"},
        ],
        reply='{"choice": 2, "reasoning": "Left."}',
        level="toy",
        signature="toy",
        condition="gold",
        expert="oracle",
        history=1,
        seed=0,
        turn=1,
        choice=2,
        options=2,
    )


@pytest.fixture
def toy(gemma_base: Any) -> tuple[Any, Encoded, str]:
    """(model, the encoded toy example, the model's config text)."""
    model, tokenizer = gemma_base
    return model, encode(_example(), tokenizer), model.config.to_json_string()


def test_a_deeper_cache_is_extended_by_the_layers_between(
    toy: tuple[Any, Encoded, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import torch

    model, item, config = toy
    ids = item.prompt + item.reply[:-1]
    deep = Stack(model, top_layers=3)  # the first 15 layers cached
    LowerCache(tmp_path, deep, config).get(item)
    assert (tmp_path / f"{lower_tag(config, 15)}-{item.key()}.pt").is_file()

    high = Stack(model, top_layers=1)  # the first 17 layers wanted
    direct = high.lower(ids)[0]

    def no_full_pass(ids: list[int]) -> Any:
        raise AssertionError("the cache ran all the lower layers again")

    monkeypatch.setattr(high, "lower", no_full_pass)
    derived = LowerCache(tmp_path, high, config).get(item)
    assert derived.shape == direct.shape
    assert torch.allclose(derived, direct, atol=1e-4, rtol=1e-4)
    assert (tmp_path / f"{lower_tag(config, 17)}-{item.key()}.pt").is_file()
    # read back from its own file now, equal to what was computed
    assert torch.equal(LowerCache(tmp_path, high, config).get(item), derived)


def test_a_cache_of_another_model_is_never_extended(
    toy: tuple[Any, Encoded, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import torch

    model, item, config = toy
    LowerCache(tmp_path, Stack(model, top_layers=2), config).get(item)  # 16 layers cached
    high = Stack(model, top_layers=1)
    full = high.lower(item.prompt + item.reply[:-1])
    calls: list[int] = []

    def counted(ids: list[int]) -> Any:
        calls.append(len(ids))
        return full

    monkeypatch.setattr(high, "lower", counted)
    other = LowerCache(tmp_path, high, config.replace("{", '{"other": 1, ', 1))
    assert torch.equal(other.get(item), full[0])
    assert calls == [len(item.prompt) + len(item.reply) - 1]  # a full pass, not the 16 layers


def test_lower_from_refuses_a_start_above_the_split(gemma_base: Any) -> None:
    model, _ = gemma_base
    with pytest.raises(ValueError, match="start must be"):
        Stack(model, top_layers=4).lower_from(None, 15)


def _with_random_lora(model: Any, top_layers: int) -> Any:
    """The model with a LoRA on every projection of its top layers whose B is not zero (peft
    starts B at zero, which would hide an adapter the fast path forgot)."""
    import torch
    from peft import LoraConfig, get_peft_model

    from escagent.train.fit import ALL_PROJECTIONS

    layers = model.config.num_hidden_layers
    torch.manual_seed(0)  # peft draws A from the global generator: the same A whatever ran before
    config = LoraConfig(
        r=4,
        lora_alpha=8,
        target_modules=list(ALL_PROJECTIONS),
        layers_to_transform=list(range(layers - top_layers, layers)),
    )
    peft_model = get_peft_model(model, config)
    generator = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for name, param in peft_model.named_parameters():
            if "lora_B" in name:
                param.copy_(torch.randn(param.shape, generator=generator) * 0.02)
    return peft_model


@pytest.mark.parametrize("top_layers", [1, 2])
def test_the_last_layer_at_the_reply_only_equals_the_full_pass(
    toy: tuple[Any, Encoded, str], top_layers: int
) -> None:
    """Logits and LoRA gradients of the fast path equal those of every position through every
    top layer, on a right-padded batch of two sequences of different lengths."""
    import torch

    model, item, _ = toy
    peft_model = _with_random_lora(model, top_layers)
    try:
        stack = Stack(peft_model.base_model.model, top_layers)
        ids = item.prompt + item.reply[:-1]
        long, short = stack.lower(ids)[0], stack.lower(ids[:-5])[0]
        batch = torch.zeros(2, long.shape[0], long.shape[1])
        batch[0], batch[1, : short.shape[0]] = long, short
        mask = torch.zeros(2, long.shape[0], dtype=torch.long)
        mask[0], mask[1, : short.shape[0]] = 1, 1
        end = short.shape[0]
        pairs = torch.tensor([[1, end - 3], [0, 4], [1, end - 1], [0, long.shape[0] - 1], [0, 5]])
        params = [p for p in peft_model.parameters() if p.requires_grad]

        def run(method: Any) -> tuple[Any, list[Any]]:
            logits = method(batch, mask, pairs)
            grads = torch.autograd.grad(logits[:, :50].square().sum(), params)
            return logits.detach(), list(grads)

        fast, fast_grads = run(stack.top_logits)
        full, full_grads = run(stack.top_logits_full)
        assert fast.shape == full.shape == (5, model.config.vocab_size)
        assert torch.allclose(fast, full, atol=2e-3, rtol=1e-4), (fast - full).abs().max()
        for a, b in zip(fast_grads, full_grads, strict=True):
            assert torch.allclose(a, b, atol=1e-3, rtol=2e-3), (a - b).abs().max()
    finally:
        peft_model.unload()


def test_a_sliding_window_layer_at_a_few_positions_equals_the_layer(gemma_base: Any) -> None:
    """On a sequence longer than the local layers' window, where the window cuts keys off."""
    import torch
    from transformers.masking_utils import create_sliding_window_causal_mask

    model, _ = gemma_base
    stack = Stack(model, top_layers=1)
    config = model.config
    index = config.layer_types.index("sliding_attention")
    length = config.sliding_window + 40
    hidden = torch.randn(1, length, config.hidden_size, generator=torch.Generator().manual_seed(1))
    positions = torch.arange(length)[None]
    mask = create_sliding_window_causal_mask(
        config=config, inputs_embeds=hidden, attention_mask=None, cache=None, position_ids=positions
    )
    rotary = model.model.rotary_emb(hidden, positions, "sliding_attention")
    with torch.no_grad():
        whole = model.model.layers[index](
            hidden, attention_mask=mask, position_embeddings=rotary, position_ids=positions
        )[0]
        at = torch.tensor([3, config.sliding_window - 1, config.sliding_window + 5, length - 1])
        some = stack.layer_at(index, hidden[0], at)
    assert torch.allclose(some, whole[at], atol=1e-3, rtol=1e-4), (some - whole[at]).abs().max()


def test_the_choice_loss_is_the_reply_loss_at_the_numbers_tokens_only(
    toy: tuple[Any, Encoded, str], tmp_path: Path
) -> None:
    """``loss="choice"`` scores exactly the chosen number's digit and the token ending it, with
    the same per-token losses as the whole-reply loss there, and the same choice logits."""
    import torch

    from escagent.train.examples import FitError
    from escagent.train.stack import batch_loss, loss_tokens

    model, item, config = toy
    other = Encoded(item.prompt[:-3] + item.prompt[-2:], item.reply, 2, 2, "toy", item.choice_at)
    stack = Stack(model, 1)
    cache = LowerCache(tmp_path, stack, config)
    assert list(loss_tokens(item, "choice")) == [item.choice_at, item.choice_at + 1]
    assert list(loss_tokens(item, "reply")) == list(range(len(item.reply)))
    with pytest.raises(FitError, match="reply or choice"):
        loss_tokens(item, "digits")
    ten = Encoded(item.prompt, item.reply, 10, 12, "toy", item.choice_at)
    assert len(loss_tokens(ten, "choice")) == 3  # both digits of 10 and what ends it
    with torch.no_grad():
        _, n_all, rows_all, _ = batch_loss(stack, cache, [item, other], 3.0, "reply")
        loss, n, rows, plain = batch_loss(stack, cache, [item, other], 3.0, "choice")
        hidden = cache.get(item)[None]
        start = len(item.prompt) - 1
        at = torch.tensor([[0, start + j] for j in loss_tokens(item, "choice")])
        logits = stack.top_logits(hidden, torch.ones(1, hidden.shape[1], dtype=torch.long), at)
    targets = torch.tensor([item.reply[j] for j in loss_tokens(item, "choice")])
    each = torch.nn.functional.cross_entropy(logits, targets, reduction="none")
    assert n == 4 and n_all == 2 * len(item.reply)
    assert torch.allclose(rows, rows_all, atol=1e-4)  # the same first digit and its successor
    assert torch.allclose(rows[0], logits[:2], atol=1e-4)
    # item's two tokens: the digit weighted 3x, the comma 1x (``other`` adds its own two)
    with torch.no_grad():
        weighted, _, _, alone = batch_loss(stack, cache, [item], 3.0, "choice")
    assert alone == pytest.approx(float(each.mean()), abs=1e-4)
    assert float(weighted) == pytest.approx(float(3 * each[0] + each[1]) / 4, abs=1e-4)
    assert math.isfinite(float(loss)) and math.isfinite(plain)
