"""One prompt slot for every world-model condition: none, gold, discovered and transferred."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.env import make
from escagent.memory import Memory

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend
from escagent.thesis import prompting

GOAL = {"actions": [{"skill": "go_to", "x": 19, "y": 8}]}
BROWN_THEN_GOAL = [{"actions": [{"skill": "probe", "x": 3, "y": 8}]}, GOAL]


def _discover(db: Path, name: str = "src") -> Memory:
    """lvl_1: walk into the brown ring at (3,8) (passable(brown)), then to the goal."""
    backend = ScriptedBackend(
        [
            {"actions": [{"skill": "probe", "x": 3, "y": 8}]},
            {"actions": [{"skill": "step", "direction": "right", "n": 1}]},
            GOAL,
        ]
    )
    record = make_agent(
        "discovery", backend=backend, memory_db=str(db), memory=name, retries=0
    ).run("lvl_1", seed=0)
    assert record.completed
    return Memory.open(db, name)


def _world_model_slot(backend: ScriptedBackend) -> str:
    text = backend.calls[0].messages[-1].content
    return text.split("[World model]\n", 1)[1].split("\n[State]", 1)[0]


def test_feedback_reads_a_discovered_world_model(tmp_path: Path) -> None:
    memory = _discover(tmp_path / "m.db")
    before, versions = memory.world_model_text(), len(memory.history())
    backend = ScriptedBackend([{"actions": [{"skill": "go_to", "x": 3, "y": 8}]}, GOAL])
    record = make_agent(
        "feedback", backend=backend, retries=0, nlwm=f"memory:{tmp_path / 'm.db'}::src"
    ).run("lvl_1", seed=0)
    assert _world_model_slot(backend) == before
    assert record.turns[0].invalid == []  # brown is believed passable: go_to may cross it
    assert (memory.world_model_text(), len(memory.history())) == (before, versions)  # read only


def test_a_version_of_the_memory_can_be_chosen(tmp_path: Path) -> None:
    memory = _discover(tmp_path / "m.db")
    first = memory.history()[0]
    backend = ScriptedBackend([GOAL])
    make_agent(
        "feedback", backend=backend, nlwm=f"memory:{tmp_path / 'm.db'}::src@{first.version}"
    ).run("lvl_1", seed=0)
    slot = _world_model_slot(backend)
    assert len(slot.splitlines()) == len(first.rules) < len(memory.world_model_rules())
    with pytest.raises(ValueError, match="no version 99"):
        make_agent(
            "feedback", backend=ScriptedBackend([GOAL]), nlwm=f"memory:{tmp_path / 'm.db'}::src@99"
        ).run("lvl_1", seed=0)


def test_single_shot_puts_the_discovered_model_in_the_thesis_slot(tmp_path: Path) -> None:
    _discover(tmp_path / "m.db")
    env = make("lvl_1")
    env.reset(seed=0)
    messages = prompting.build_messages(
        env, "lvl_1", f"memory:{tmp_path / 'm.db'}::src", "base", "text"
    )
    user = messages[-1]["content"] if isinstance(messages[-1], dict) else messages[-1].content
    assert "[Object Affordances]" in user
    assert "brown : The agent can walk onto brown cells and through them." in user


def test_discovery_can_start_from_another_memory(tmp_path: Path) -> None:
    source = _discover(tmp_path / "m.db")
    backend = ScriptedBackend([GOAL])
    make_agent(
        "discovery",
        backend=backend,
        memory_db=str(tmp_path / "m.db"),
        memory="copy",
        start_from="src",
    ).run("lvl_1", seed=0)
    assert _world_model_slot(backend) == source.world_model_text()


def test_unknown_condition_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="nlwm must be one of none, gold"):
        make_agent("feedback", nlwm="silver")
