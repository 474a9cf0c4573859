"""The discovery agent: the environment verifies, the memory carries across levels, and the
planner's insistence never makes a rule true."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from escagent.levels import parse_level
from escagent.memory import Memory
from escagent.memory.gold import gold_rules

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend

WALL_LEVEL = parse_level(
    "name: wall\nstart: 1, 1\ngrid:\n.......\n..w....\n.....g.\n.......\n", source="wall.level"
)


def reply(*actions: Any, hypotheses: list[dict] | None = None) -> dict:
    return {"reasoning": "", "hypotheses": hypotheses or [], "actions": list(actions)}


def skill(name: str, **args: Any) -> dict:
    return {"skill": name, **args}


def agent(backend: ScriptedBackend, db: Path, **options: Any):
    return make_agent(
        "discovery", backend=backend, memory_db=str(db), memory="m", retries=0, **options
    )


def test_walking_through_brown_verifies_passable_brown(tmp_path: Path) -> None:
    backend = ScriptedBackend(
        [reply(skill("probe", x=3, y=8)), reply(skill("step", direction="left", n=1))]
    )
    record = agent(backend, tmp_path / "m.db", llm_calls=2).run("lvl_1", seed=0)
    assert "passable(brown)" in record.discoveries
    assert "brown" in backend.calls[1].messages[-1].content.split("[State]")[0]
    assert record.memory_result.world_model_recall == 0.5  # goal(green) is not verified yet
    assert record.memory_result.world_model_precision == 1.0


def test_memory_carries_from_lvl_3_to_lvl_9(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    lvl3 = ScriptedBackend(
        [
            reply(skill("push", direction="right", n=6)),
            reply(skill("step", direction="down", n=1), skill("go_to", x=19, y=9)),
        ]
    )
    first = agent(lvl3, db).run("lvl_3", seed=0)
    assert first.completed
    found = set(first.discoveries)
    assert {"pushable(orange)", "goal(green)"} <= found
    assert any(rule.startswith("push(orange onto pink)") for rule in found)

    lvl9 = ScriptedBackend([reply(skill("face", direction="down"))])
    second = agent(lvl9, db, llm_calls=1).run("lvl_9", seed=0)
    first_prompt = lvl9.calls[0].messages[-1].content
    world_model = first_prompt.split("[World model]\n", 1)[1].split("\n[State]", 1)[0]
    memory = Memory.open(db, "m")
    assert world_model == memory.world_model_text() != ""
    for rule in memory.verified():
        assert rule.sentence in world_model
    assert second.discoveries == []  # nothing new verified by turning in place


def test_an_insisted_false_hypothesis_is_refuted_not_believed(tmp_path: Path) -> None:
    insist = [{"rule": "passable(grey)", "test": "walk into the grey cells"}]
    backend = ScriptedBackend(
        [reply(skill("face", direction="up"), hypotheses=insist)]
        + [reply(skill("probe", x=2, y=1), hypotheses=insist)] * 3
    )
    record = agent(backend, tmp_path / "m.db", llm_calls=4).run(WALL_LEVEL, seed=0)
    memory = Memory.open(tmp_path / "m.db", "m")
    assert memory.status("passable(grey)") == "refuted"
    assert "passable(grey)" not in record.discoveries
    assert "blocks(grey)" in record.discoveries
    assert [r.text for r in memory.verified()] == ["blocks(grey)"]
    assert memory.world_model_text().startswith("Grey cells stop the agent")


def test_unreadable_hypotheses_are_told_back(tmp_path: Path) -> None:
    backend = ScriptedBackend(
        [
            reply(skill("face", direction="up"), hypotheses=[{"rule": "grey is lava", "test": ""}]),
            reply(skill("face", direction="down")),
        ]
    )
    record = agent(backend, tmp_path / "m.db", llm_calls=2).run("lvl_1", seed=0)
    assert any("is not a rule" in note for note in record.turns[0].invalid)
    assert "is not a rule" in backend.calls[1].messages[-1].content


def test_gold_rules_exist_for_every_curriculum_level() -> None:
    for level in ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"):
        assert gold_rules(level)


def test_discovery_works_with_every_action_interface(tmp_path: Path) -> None:
    plans = {"lrf": [2] * 14, "udlr": [0] * 14, "skills": [skill("go_to", x=19, y=8)]}
    for actions, items in plans.items():
        backend = ScriptedBackend([reply(*items)])
        record = agent(backend, tmp_path / f"{actions}.db", actions=actions, chunk=14).run(
            "lvl_1", seed=0
        )
        assert record.completed and record.discoveries == ["goal(green)"], actions
