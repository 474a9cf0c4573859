"""``benchmarks/heldout_choices.py``'s options and adapter lookup (the scoring itself is the fit's
:func:`~escagent.train.stack.batch_loss` and :func:`~escagent.train.stack.predicted_choices`,
tested in ``tests/train``)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest


@pytest.fixture
def heldout_choices(load_benchmark: Callable[[str], ModuleType]) -> ModuleType:
    return load_benchmark("heldout_choices")


def test_adapters_repeat_and_the_split_defaults_are_the_fits(heldout_choices) -> None:
    from escagent.train.fit import FitConfig

    args = heldout_choices.parser().parse_args(
        ["--data", "d.jsonl", "--cache", "c", "--adapter", "planner", "--adapter", "none"]
    )
    assert args.adapter == ["planner", "none"] and args.conditions == "discovered"
    assert (args.heldout, args.seed) == (FitConfig().heldout, FitConfig().seed)
    with pytest.raises(SystemExit):
        heldout_choices.parser().parse_args(["--data", "d.jsonl", "--cache", "c"])


def test_shipped_names_resolve_and_the_split_follows_the_adapter(
    heldout_choices, tmp_path: Path
) -> None:
    from escagent.backends.adapters import shipped_adapters

    assert heldout_choices._folder("none") is None
    assert heldout_choices._folder("planner") == shipped_adapters()["planner"]
    (tmp_path / "adapter_config.json").write_text(json.dumps({"layers_to_transform": [16, 17]}))
    assert heldout_choices._folder(str(tmp_path)) == tmp_path
    assert heldout_choices._top_layers(None, 18) == 1
    assert heldout_choices._top_layers(tmp_path, 18) == 2
    assert heldout_choices._top_layers(heldout_choices._folder("planner"), 18) == 1
