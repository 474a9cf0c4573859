"""``benchmarks/reply_audit.py`` counts what a model row replied and whether its episodes are
another agent's, move for move (the README's "every reply was options 1-4" claims come from it)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest


@pytest.fixture
def reply_audit(load_benchmark: Callable[[str], ModuleType]) -> ModuleType:
    return load_benchmark("reply_audit")


def _record(level: str, actions: list[int], calls: list[dict[str, Any] | None]) -> str:
    turns = [{"call": c} for c in calls]
    return json.dumps({"level": level, "seed": 0, "actions": actions, "turns": turns})


def test_counts_parsed_cut_off_same_reply_and_same_actions(reply_audit: ModuleType) -> None:
    first = {"parsed": {"choices": [1, 2, 3, 4], "reasoning": "a"}, "error_kind": None}
    other = {"parsed": {"choices": [2], "reasoning": "b"}, "error_kind": None}
    cut = {"parsed": None, "error_kind": "truncated"}
    a, b = "generated:test-x/000", "generated:test-x/001"
    rows = [
        (a, 0, 1, _record(a, [2, 2, 1], [first, first, None])),
        (b, 0, 0, _record(b, [0, 2], [first, other, cut])),
    ]
    against = {
        (a, 0): {"level": a, "seed": 0, "actions": [2, 2, 1], "completed": True},
        (b, 0): {"level": b, "seed": 0, "actions": [0, 2, 2], "completed": True},
    }
    result = reply_audit.audit(rows, "set", against)
    g = result["groups"]["test-x"]
    assert result["most_common_reply"] == json.dumps({"choices": [1, 2, 3, 4]})
    assert (g["episodes"], g["solved"], g["calls"], g["parsed"], g["cut_off"]) == (2, 1, 5, 4, 1)
    assert g["same_reply"] == 3
    assert (g["compared"], g["same_actions"], g["solved_other"], g["solved_both"]) == (2, 1, 2, 1)
    by_level = reply_audit.audit(rows, "level", None)["groups"]
    assert set(by_level) == {a, b} and "compared" not in by_level[a]


def test_a_broken_against_file_names_its_line(reply_audit: ModuleType, tmp_path: Path) -> None:
    path = tmp_path / "records.jsonl"
    path.write_text('{"level": "lvl_1", "seed": 0, "actions": []}\nnot json\n', encoding="utf-8")
    with pytest.raises(SystemExit, match=r"records.jsonl:2: not an episode record"):
        reply_audit.load_against(path)
