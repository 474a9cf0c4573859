"""Closed-loop episodes driven by a scripted planner: recovery from blocked moves, invalid skills
and unparseable replies, and reaching the goal on lvl_1, lvl_3 and lvl_5 with every interface."""

from __future__ import annotations

from typing import Any

import pytest
from escagent.levels import parse_level

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend

WALL_LEVEL = parse_level(
    "name: wall\nstart: 1, 1\ngrid:\n.......\n..w....\n.....g.\n.......\n", source="wall.level"
)


def reply(*actions: Any, reasoning: str = "", hypotheses: list[dict] | None = None) -> dict:
    return {"reasoning": reasoning, "hypotheses": hypotheses or [], "actions": list(actions)}


def skill(name: str, **args: Any) -> dict:
    return {"skill": name, **args}


def run(level: Any, replies: list[Any], actions: str = "skills", **options: Any):
    backend = ScriptedBackend(replies)
    agent = make_agent("feedback", backend=backend, actions=actions, retries=0, **options)
    return agent.run(level, seed=0), backend


def prompt_of(backend: ScriptedBackend, call: int) -> str:
    return backend.calls[call].messages[-1].content


def test_recovers_from_a_blocked_move() -> None:
    record, backend = run(
        WALL_LEVEL,
        [
            reply(skill("step", direction="right", n=4)),
            reply(skill("step", direction="down", n=1), skill("step", direction="right", n=4)),
        ],
    )
    assert record.completed and record.llm_calls == 2
    first = record.turns[0]
    assert first.actions == [2] and "blocked" in (first.stopped_early or "")
    assert "grey cell at (2,1)" in first.report
    # the second prompt shows the planner what happened
    assert "grey cell at (2,1)" in prompt_of(backend, 1)
    assert record.actions == [2, 1, 2, 0, 2, 2, 2, 2]


def test_recovers_from_an_invalid_skill() -> None:
    record, backend = run(
        WALL_LEVEL,
        [
            reply(skill("go_to", x=40, y=1)),
            reply(skill("go_to", x=2, y=1)),
            reply(skill("face")),
            reply(skill("go_to", x=5, y=2)),
        ],
    )
    assert record.completed and record.llm_calls == 4
    assert "outside the grid" in record.turns[0].invalid[0]
    assert "grey, which the world model does not say is passable" in record.turns[1].invalid[0]
    assert "face needs a direction" in record.turns[2].invalid[0]
    assert "Rejected: item 1 (go_to(x=40, y=1))" in prompt_of(backend, 1)
    assert record.turns[0].actions == [] and record.turns[3].actions


def test_recovers_from_unparseable_and_empty_replies() -> None:
    record, backend = run(
        WALL_LEVEL,
        ["this is not json", "", reply(skill("go_to", x=5, y=2))],
    )
    assert record.completed and record.llm_calls == 3
    assert record.turns[0].call is not None and record.turns[0].call.error_kind == "invalid_json"
    assert record.turns[1].call is not None and record.turns[1].call.error_kind == "empty"
    assert "your reply could not be used (invalid_json" in prompt_of(backend, 1)


def test_budgets_end_the_episode() -> None:
    record, _ = run(WALL_LEVEL, ["no"] * 5, llm_calls=3)
    assert not record.completed and record.llm_calls == 3
    assert record.stop_reason == "budget exhausted: llm_calls"
    record, _ = run(WALL_LEVEL, [reply(0, 1)] * 5, actions="lrf", env_steps=6)
    assert not record.completed and record.steps == 6
    assert record.stop_reason == "budget exhausted: env_steps"


def test_lvl_1_with_each_interface() -> None:
    for actions, replies in {
        "lrf": [reply(*[2] * 8), reply(*[2] * 6)],
        "udlr": [reply(*[0] * 8), reply(*[0] * 6)],
        "skills": [reply(skill("step", direction="right", n=8)), reply(skill("go_to", x=19, y=8))],
    }.items():
        record, _ = run("lvl_1", replies, actions=actions, chunk=8)
        assert record.completed and record.steps == 14, actions
        assert record.actions == [2] * 14


def test_lvl_3_through_the_button_door() -> None:
    # push the crate (9,8) onto the button (12,8); the blue door (18,9) opens; walk through it
    record, _ = run(
        "lvl_3",
        [
            reply(skill("push", direction="right", n=6)),
            reply(skill("step", direction="down", n=1), skill("go_to", x=19, y=9)),
        ],
    )
    assert record.completed
    kinds = [e.kind for e in record.turns[0].events]
    assert "doors_opened" in kinds and "hollow" in record.turns[0].report
    assert record.turns[0].stopped_early is None  # doors opening on the last push ends the chunk


def test_lvl_5_with_the_key() -> None:
    # walk into the yellow key (13,8), then into the cyan door (18,8), then onto the goal
    record, _ = run(
        "lvl_5",
        [
            reply(skill("probe", x=13, y=8)),
            reply(skill("probe", x=18, y=8)),
            reply(skill("go_to", x=19, y=8)),
        ],
    )
    assert record.completed and record.llm_calls == 3
    assert "key_picked_up" in [e.kind for e in record.turns[0].events]
    assert "key_door_opened" in [e.kind for e in record.turns[1].events]
    assert record.steps == 14


def test_gold_nlwm_goes_into_the_prompt_and_the_belief() -> None:
    record, backend = run(
        "lvl_1", [reply(skill("go_to", x=3, y=8)), reply(skill("go_to", x=19, y=8))], nlwm="gold"
    )
    assert "False Walls, which the agent can move through" in prompt_of(backend, 0)
    assert record.turns[0].invalid == []  # brown is believed passable with the gold NLWM
    assert record.completed


@pytest.mark.parametrize("agent", ["feedback", "discovery"])
def test_records_have_the_single_shot_summary_fields(agent: str, tmp_path) -> None:
    backend = ScriptedBackend([reply(skill("go_to", x=19, y=8))])
    options: dict[str, Any] = {"memory_db": str(tmp_path / "m.db")} if agent == "discovery" else {}
    record = make_agent(agent, backend=backend, **options).run("lvl_1", seed=0)
    data = record.model_dump()
    for key in (
        "level",
        "agent",
        "completed",
        "steps",
        "actions",
        "plan",
        "llm_calls",
        "input_tokens",
        "output_tokens",
        "seconds",
        "turns",
        "budgets",
    ):
        assert key in data
    assert record.agent == agent and record.completed and record.input_tokens > 0
