"""``benchmarks/trained_planner.py``'s scripted rows: ``follow-advice`` copies the option the
discovery turn's ``[Safe experiment]`` section names (the ceiling of a model that learned only to
copy the advice), ``always-first`` answers 1; both run through the real loop at the row budget."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from escagent.agents import make_agent
from escagent.agents.llm_common import gold_world_model
from escagent.backends import ScriptedBackend
from escagent.planning.advice import advised_option


@pytest.fixture
def trained_planner(load_benchmark: Callable[[str], ModuleType]) -> ModuleType:
    return load_benchmark("trained_planner")


def test_the_call_budget_reaches_every_closed_loop_row(trained_planner: ModuleType) -> None:
    table = trained_planner.rows("planner", llm_calls=17)
    for label, (agent, options) in table.items():
        if agent in ("feedback", "discovery"):
            assert options["llm_calls"] == 17, label
    assert trained_planner.rows("planner")["follow-advice"][1]["llm_calls"] == 6


def test_follow_advice_answers_the_advised_option_and_solves_lvl_1(
    trained_planner: ModuleType,
) -> None:
    agent, options = trained_planner.rows("planner", llm_calls=20)["follow-advice"]
    record = make_agent(agent, **trained_planner._built(options)).run("lvl_1", seed=0)
    assert record.completed
    named = 0
    for turn in record.turns:
        assert turn.call is not None
        advised = advised_option(turn.call.messages[-1]["content"])
        named += advised is not None
        assert turn.call.parsed is not None and turn.call.parsed["choice"] == (advised or 1)
    assert named >= 1  # the advice named an option at least once, and it was the one taken


def test_the_gold_row_gives_the_trained_planner_the_levels_rules(
    trained_planner: ModuleType,
) -> None:
    table = trained_planner.rows("planner", llm_calls=9)
    agent, options = table["trained-gold"]
    assert agent == "feedback" and options["nlwm"] == "gold"
    assert options["backend_options"]["adapter"] == "planner" and options["llm_calls"] == 9
    assert "nlwm" not in table["trained-feedback"][1]  # its contrast: the same loop, no rules
    assert ("trained-gold", "trained-feedback") in trained_planner.CONTRASTS
    scripted = {**options, "backend": ScriptedBackend([{"choice": 1, "reasoning": "r"}] * 9)}
    record = make_agent(agent, **scripted).run("lvl_1", seed=0)
    first = record.turns[0].call
    assert first is not None
    prompt = first.messages[-1]["content"]
    world = prompt.split("[World model]")[1].split("[State]")[0]
    assert gold_world_model("lvl_1") in world


@pytest.mark.parametrize(("played", "replayed"), [(2, 1), (1, 2)])
def test_a_deterministic_row_plays_the_first_seeds_and_replays_the_rest(
    trained_planner: ModuleType,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    played: int,
    replayed: int,
) -> None:
    out, records = tmp_path / "summary.json", tmp_path / "records.jsonl"
    argv = ["trained_planner.py", "-l", "lvl_1", "--seeds", "3", "--rows", "always-first"]
    argv += ["--played", str(played), "--out", str(out), "--records", str(records)]
    monkeypatch.setattr(sys, "argv", argv)
    trained_planner.main()
    row = json.loads(out.read_text())["rows"]["always-first"]
    assert (row["episodes"], row["solved"], row["replayed"]) == (3, 3, replayed)
    assert len(records.read_text().splitlines()) == 3 - replayed  # the episodes played
