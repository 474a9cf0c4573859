"""``benchmarks/advice_probe.py``: the probe reads a label that the features carry linearly and not
one they do not, and examples without a cache file are counted, not guessed."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest


@pytest.fixture
def advice_probe(load_benchmark: Callable[[str], ModuleType]) -> ModuleType:
    return load_benchmark("advice_probe")


@dataclass
class _Item:
    name: str
    prompt: list[int]
    choice_at: int
    advised: int | None
    choice: int

    def key(self) -> str:
        return self.name


def test_the_probe_reads_what_the_features_carry(advice_probe: ModuleType) -> None:
    torch = pytest.importorskip("torch")
    generator = torch.Generator().manual_seed(0)
    labels = torch.randint(1, 5, (240,), generator=generator)
    features = torch.randn(240, 32, generator=generator)
    features[:, :4] += 3 * torch.nn.functional.one_hot(labels - 1, 4)  # the label, linearly
    shuffled = labels[torch.randperm(240, generator=generator)].tolist()  # unrelated to them
    train, held = features[:200], features[200:]
    _, carried = advice_probe._probe(train, labels[:200].tolist(), held, labels[200:].tolist(), 0)
    _, noise = advice_probe._probe(train, shuffled[:200], held, shuffled[200:], 0)
    assert carried > 0.9
    assert noise < 0.5


def test_examples_without_a_cache_file_are_left_out_and_counted(
    advice_probe: ModuleType, tmp_path: Path
) -> None:
    torch = pytest.importorskip("torch")
    kept = _Item("a", [5, 6, 7], 2, 3, 3)
    torch.save(torch.arange(24, dtype=torch.float32).reshape(6, 4), tmp_path / "tag-a.pt")
    rows, items, missing = advice_probe._features(
        [kept, _Item("b", [1], 1, None, 1)], tmp_path, "tag"
    )
    assert missing == 1 and items == [kept]
    assert advice_probe._labels(items) == ([3], [3])
    assert advice_probe._labels([_Item("c", [1], 1, None, 2)]) == ([0], [2])  # no advice: 0
    # the hidden state at the position that writes the chosen number's first digit
    assert rows[0].tolist() == [16.0, 17.0, 18.0, 19.0]
    with pytest.raises(SystemExit, match="no cached example"):
        advice_probe._features([_Item("b", [1], 1, None, 1)], tmp_path, "tag")
