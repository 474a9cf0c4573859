"""The actor stops at surprises; the history keeps recent turns whole and summarises older ones."""

from __future__ import annotations

from escagent.env import make

from escagent import actor
from escagent.history import History, summarise
from escagent.types import MOVE_EVENTS, PlannedStep, TurnRecord


def _steps(actions: str, expects: frozenset[str] = MOVE_EVENTS) -> list[PlannedStep]:
    return [PlannedStep(int(a), expects) for a in actions]


def test_actor_runs_a_plain_chunk_to_its_end() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    out = actor.execute(env, _steps("2222"), max_steps=100)
    assert out.actions == [2, 2, 2, 2] and out.stopped_early is None
    assert env.agent_pos == (9, 8) and len(out.steps) == 4


def test_actor_stops_when_blocked() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    # turn left (face up) and walk: (5,7), (5,6), (5,5) is brown (passable), (5,4), ... edge at y=0
    out = actor.execute(env, _steps("0" + "2" * 12), max_steps=100)
    assert out.stopped_early is not None and "blocked" in out.stopped_early
    assert env.agent_pos == (5, 0) and len(out.actions) == 10


def test_actor_stops_on_an_unexpected_push_but_not_an_expected_one() -> None:
    env = make("lvl_3")  # crate at (9, 8) in the agent's row
    env.reset(seed=0)
    out = actor.execute(env, _steps("22222"), max_steps=100)
    assert out.stopped_early is not None and "crate_pushed" in out.stopped_early
    assert len(out.actions) == 4  # the 4th forward pushed the crate
    env.reset(seed=0)
    pushes = MOVE_EVENTS | {"crate_pushed"}
    out = actor.execute(env, _steps("22222", pushes), max_steps=100)
    assert out.stopped_early is None and len(out.actions) == 5


def test_actor_respects_the_step_budget_and_the_goal() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    out = actor.execute(env, _steps("2" * 20), max_steps=3)
    assert out.actions == [2, 2, 2] and out.stopped_early == "the step budget ran out"
    env.reset(seed=0)
    out = actor.execute(env, _steps("2" * 20), max_steps=100)
    assert out.terminated and len(out.actions) == 14 and out.stopped_early == "the goal was reached"


def _turn(i: int, env_actions: str) -> TurnRecord:
    env = make("lvl_1")
    env.reset(seed=0)
    out = actor.execute(env, _steps(env_actions), max_steps=100)
    return TurnRecord(
        index=i,
        requested=list(env_actions),
        actions=out.actions,
        events=[e.to_dict() for e in out.events],
        report=f"report {i}",
    )


def test_follow_feeds_each_observation_to_the_policy_until_the_goal_or_the_limit() -> None:
    env = make("lvl_1")
    obs, _ = env.reset(seed=0)
    seen: list[int] = []

    def forward(observation: dict) -> int:
        seen.append(int(observation["direction"]))
        return 2

    out = actor.follow(env, obs, forward)
    assert out.terminated and not out.truncated and out.actions == [2] * 14
    assert len(seen) == 14 and len(out.steps) == 14
    env = make("lvl_1", max_steps=5)
    obs, _ = env.reset(seed=0)
    turning = actor.follow(env, obs, lambda _obs: 0)
    assert turning.truncated and not turning.terminated and turning.actions == [0] * 5
    assert [e.kind for e in turning.events] == ["turned"] * 5


def test_history_keeps_the_last_turns_and_summarises_the_rest() -> None:
    history = History(keep_last=2)
    assert history.render() == "Nothing yet: this is the first turn."
    for i in range(4):
        history.add(_turn(i, "0" + "2" * 12 if i == 0 else "22"))
    text = history.render()
    assert "Earlier turns 1-2 in short:" in text
    assert "turn 1: 10 steps, moved from (5,8) to (5,0), blocked by the edge" in text
    assert "Turn 3: you asked for" in text and "report 3" in text and "report 1" not in text


def test_summary_names_what_blocked_the_agent() -> None:
    line = summarise(_turn(0, "0" + "2" * 12))
    assert "blocked by the edge at (5,-1)" in line
