"""The two-part model of :mod:`escagent.train.stack` on the real packaged Gemma: the frozen
layers' cache, and a cache of a run with more adapted layers extended instead of recomputed."""

from __future__ import annotations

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
