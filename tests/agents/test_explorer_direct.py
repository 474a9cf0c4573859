"""The goal-first explorer (``strategy="direct"``): the goal as soon as the verified rules reach
it, a plan under the favourable hypothesis tried through its safe tests, the survey's fixed
order otherwise. The hand-made layouts of the seek tests, the built-in levels from an empty
memory, a filled memory, and the never-spoil property on random small solvable rooms."""

from __future__ import annotations

import pytest
from escagent.env import make
from escagent.levels import Level

from escagent.agents.explorer import ExplorerAgent
from escagent.types import EpisodeRecord

from .test_explorer_seek import (
    CRATE_GAP,
    DISTRACTOR,
    KEY_POCKET,
    TWO_BUTTONS,
    _replay_completes,
    _small_level,
    _solvable,
)


@pytest.mark.parametrize(
    ("level", "first"),
    [
        (CRATE_GAP, "walk orange floor"),  # the survey pushes this crate into the gap
        (KEY_POCKET, "walk cyan floor"),
        (DISTRACTOR, "walk orange floor"),
        (TWO_BUTTONS, "walk blue floor"),
    ],
)
def test_solves_the_hand_made_layouts(level: Level, first: str) -> None:
    record = ExplorerAgent(strategy="direct").run(level, seed=0)
    assert record.completed, (record.error, record.plan)
    assert _replay_completes(record, level)
    assert record.tests[0] == first
    assert record.memory_result.world_model_precision == 1.0
    assert record.extra["strategy"] == "direct"


@pytest.mark.parametrize("level", ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"])
def test_solves_every_built_in_level_from_an_empty_memory(level: str) -> None:
    record = ExplorerAgent(strategy="direct").run(level, seed=0)
    assert record.completed, (record.error, record.plan)
    assert record.memory_result.world_model_precision == 1.0
    assert record.steps <= ExplorerAgent().run(level, seed=0).steps  # never more than the survey


def test_stops_testing_once_the_goal_is_in_reach() -> None:
    """lvl_9: the survey tests every situation first; once brown is verified passable the goal
    is reachable around the crates, and nothing else is tested."""
    record = ExplorerAgent(strategy="direct").run("lvl_9", seed=0)
    assert record.tests == ["walk brown floor"]
    assert record.plan.startswith("goal under tests walk brown floor")
    assert len(ExplorerAgent().run("lvl_9", seed=0).tests) > 10


def test_on_a_filled_memory_it_goes_straight_to_the_goal(tmp_path: object) -> None:
    """Once the memory holds the rules (the survey's curriculum over the built-in levels),
    lvl_12 is one plan to the goal: no test, near the oracle's 40 steps."""
    db = f"{tmp_path}/memory.db"
    for level in ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"):
        ExplorerAgent(memory_db=db).run(level, seed=0)
    record = ExplorerAgent(memory_db=db, strategy="direct").run("lvl_12", seed=0)
    assert record.completed
    assert record.tests == []
    assert record.plan.startswith("goal")
    assert record.steps <= 50  # measured: 44


def test_along_the_curriculum_every_level_is_solved(tmp_path: object) -> None:
    """One memory along lvl_1, 3, 5, 9, 11, 12, as ``direct`` alone fills it. lvl_5: the key
    route is as cheap as the verified walk through the brown ring, so the tie search takes it
    (the oracle's 14 steps). That leaves the key's door known and nothing about crates and keys,
    the memory on which lvl_12 was lost twice: its favourable plan spent the only key into the
    crate wedged against the frame, and its fallback order pushed a crate into the only key
    first; the key guard (``planning/keyguard.py``) refuses the first and asks the second last."""
    db = f"{tmp_path}/memory.db"
    records = {}
    for i, level in enumerate(("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")):
        agent = ExplorerAgent(memory_db=db, memory="curriculum", episode=i, strategy="direct")
        records[level] = agent.run(level, seed=0)
        assert records[level].completed, (level, records[level].error, records[level].plan)
    assert records["lvl_5"].steps == 14
    assert records["lvl_5"].tests == ["walk yellow floor", "walk cyan yellow"]
    assert "push orange yellow floor" not in records["lvl_12"].tests


@pytest.fixture(scope="module")
def small_runs() -> list[tuple[Level, EpisodeRecord]]:
    """The seek tests' 20 random small rooms the oracle solves, played from an empty memory."""
    import random

    rng = random.Random(7)
    levels = [lv for lv in (_small_level(rng, i) for i in range(40)) if _solvable(_reset(lv))]
    return [(lv, ExplorerAgent(strategy="direct").run(lv, seed=0)) for lv in levels[:20]]


def _reset(level: Level) -> object:
    env = make(level)
    env.reset(seed=0)
    return env


def test_solves_the_random_small_rooms(small_runs: list[tuple[Level, EpisodeRecord]]) -> None:
    assert all(record.completed for _, record in small_runs)  # measured: 20 of 20
    assert all(_replay_completes(record, level) for level, record in small_runs)


def test_never_spoils_a_solvable_room(small_runs: list[tuple[Level, EpisodeRecord]]) -> None:
    """Replaying each episode turn by turn, no turn turns a solvable state unsolvable."""
    for level, record in small_runs:
        env = make(level)
        env.reset(seed=0)
        for turn in record.turns:
            before = _solvable(env)
            for a in turn.actions:
                env.step(a)
            assert not before or _solvable(env), (level.name, turn.reasoning)
