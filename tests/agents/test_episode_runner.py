"""The episode runner: one place builds the environment and the record, for every agent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from escagent.env import make

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend
from escagent.episode import Episode, Played, run_episode
from escagent.media import GIF_TILE, record_frames


def _walk(n: int) -> dict[str, object]:
    return {
        "reasoning": "",
        "hypotheses": [],
        "actions": [{"skill": "step", "direction": "up", "n": n}],
    }


def _first_frame(level: str, seed: int, random_goal: bool) -> np.ndarray:
    env = make(level, random_goal=random_goal)
    env.reset(seed=seed)
    return np.asarray(env.get_full_render(False, GIF_TILE))


@pytest.mark.parametrize("agent", ["feedback", "discovery"])
def test_a_replay_shows_the_goal_the_episode_had(agent: str, tmp_path: Path) -> None:
    """``random_goal=False`` is recorded, so the GIF/PNG replay of a ``*_rand`` level draws the
    level's fixed goal, not one drawn at random (the feedback agent used to leave it out)."""
    extra = {"memory_db": str(tmp_path / "m.db")} if agent == "discovery" else {}
    seed = next(
        s
        for s in range(20)
        if not np.array_equal(
            _first_frame("lvl_3_rand", s, True), _first_frame("lvl_3_rand", s, False)
        )
    )
    built = make_agent(
        agent,
        backend=ScriptedBackend([_walk(1)], when_exhausted="repeat"),
        random_goal=False,
        llm_calls=2,
        **extra,
    )
    record = built.run("lvl_3_rand", seed=seed)
    assert record.config["random_goal"] is False
    replayed = record_frames(record)
    assert np.array_equal(replayed[0].image, _first_frame("lvl_3_rand", seed, False))


class _Counter:
    """A minimal agent on the runner: two turns with fixed actions, no model."""

    name = "counter"
    max_steps = 5

    def play(self, episode: Episode) -> Played:
        from escagent.actor import play
        from escagent.types import TurnRecord

        actions: list[int] = []
        for index, chunk in enumerate(([2, 2], [1, 2, 2, 2, 2])):
            outcome = play(episode.env, chunk)
            actions += outcome.actions
            episode.add_turn(TurnRecord(index=index, actions=outcome.actions))
        return Played(completed=False, actions=actions, plan="two chunks")


def test_the_runner_fills_the_common_fields() -> None:
    seen: list[int] = []
    record = run_episode(_Counter(), "lvl_1", seed=3, observer=lambda t: seen.append(t.index))
    assert seen == [0, 1] and len(record.turns) == 2
    # the environment's limit of 5 steps cut the second chunk: steps are what it executed
    assert record.steps == 5 == len(record.actions)
    assert record.budgets == {"max_steps": 5} and record.config == {}
    assert (record.level, record.agent, record.seed, record.plan) == (
        "lvl_1",
        "counter",
        3,
        "two chunks",
    )
    assert record.llm_calls == 0 and record.seconds > 0


def test_model_calls_and_tokens_are_summed_over_the_turns() -> None:
    backend = ScriptedBackend([_walk(2)], when_exhausted="repeat")
    record = make_agent("feedback", backend=backend, llm_calls=3, retries=0).run("lvl_1", seed=0)
    calls = [t.call for t in record.turns if t.call is not None]
    assert record.llm_calls == len(calls) == backend.call_count == 3
    assert record.input_tokens == sum(c.input_tokens for c in calls) > 0
    assert record.output_tokens == sum(c.output_tokens for c in calls) > 0


def test_records_keep_typed_events_and_typed_views_through_json(tmp_path: Path) -> None:
    from escagent.types import EpisodeRecord, Event, GoalReached, MemoryResult, OracleFacts

    oracle = make_agent("oracle").run("lvl_1", seed=0)
    assert isinstance(oracle.turns[0].events[-1], GoalReached)
    facts = oracle.oracle
    assert isinstance(facts, OracleFacts) and facts.optimal and facts.configurations > 0
    assert oracle.memory_result is None and oracle.stop_reason is None
    again = EpisodeRecord.model_validate_json(oracle.model_dump_json())
    assert all(isinstance(e, Event) for t in again.turns for e in t.events)
    assert again.turns[0].events == oracle.turns[0].events
    assert again.model_dump_json() == oracle.model_dump_json()  # the same JSON both ways
    assert oracle.model_dump()["turns"][0]["events"][-1] == {"kind": "goal_reached", "at": [19, 8]}

    explorer = make_agent("explorer", memory_db=str(tmp_path / "m.db")).run("lvl_1", seed=0)
    memory = explorer.memory_result
    assert isinstance(memory, MemoryResult) and memory.world_model_recall == 1.0
    assert explorer.discoveries and explorer.tests is not None
    assert "discoveries" not in explorer.extra  # typed fields, not extra keys, in memory
    extra = json.loads(explorer.model_dump_json())["extra"]  # ... and flat keys in the JSON
    assert extra["world_model_precision"] == memory.world_model_precision
    assert extra["discoveries"] == explorer.discoveries
    looped = make_agent(
        "feedback", backend=ScriptedBackend([_walk(1)], when_exhausted="repeat"), llm_calls=1
    ).run("lvl_1", seed=0)
    assert looped.stop_reason == "budget exhausted: llm_calls"
