"""The oracle's plans reach the goal in the real environment and are shortest.

Optimality is checked independently of the oracle's bit-parallel bounded search: against a plain
breadth-first search over the simulator (no bound, no bit tricks) on many small random levels and
on built-in levels, and against exhaustive enumeration of every shorter action sequence in the real
environment on small hand-made levels.
"""

from __future__ import annotations

import itertools
import json
import random
from collections import deque
from pathlib import Path

import pytest
from escagent.env import EscGridEnv, make
from escagent.levels import builtin_names

from escagent.planning import oracle
from escagent.planning.oracle import optimal_steps, oracle_steps, solve, solve_level
from escagent.planning.search import BEAM_ORDERS, Search
from escagent.planning.simulator import State, World, from_env, from_level, run, step

from .planning_levels import level_from_rows, random_level

#: Levels whose exact search exceeds the default budget (plans there are flagged not optimal).
UNPROVEN = {"lvl_13a", "lvl_13b"}


def _reaches_goal(level: object, seed: int | None, actions: list[int]) -> bool:
    env = make(level)  # type: ignore[arg-type]
    env.reset(seed=seed)
    for i, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated:
            return i == len(actions) - 1  # the goal exactly at the plan's end
        if truncated:
            return False
    return False


def _plain_bfs(world: World, state: State, limit: int = 400_000) -> int | None:
    """Shortest plan length by textbook breadth-first search over the simulator."""
    depth = {state: 0}
    queue = deque([state])
    while queue:
        s = queue.popleft()
        if world.is_goal(s):
            return depth[s]
        for action in (0, 1, 2):
            n = step(world, s, action)
            if n not in depth:
                depth[n] = depth[s] + 1
                queue.append(n)
        assert len(depth) < limit, "reference search too large for a unit test"
    return None


def test_lvl_1_takes_14_steps() -> None:
    plan = solve_level("lvl_1")
    assert plan.steps == 14 and plan.optimal
    assert plan.actions == [2] * 14
    assert _reaches_goal("lvl_1", None, plan.actions)


@pytest.mark.parametrize("name", [n for n in builtin_names() if n not in UNPROVEN])
def test_every_builtin_level_is_solved_optimally(name: str) -> None:
    seeds = [0, 1, 2] if name.endswith("_rand") else [None]
    for seed in seeds:
        plan = solve_level(name, seed)
        assert plan.actions is not None and plan.optimal, (name, seed, plan.reason)
        assert plan.lower_bound == plan.steps
        assert _reaches_goal(name, seed, plan.actions), (name, seed)


@pytest.mark.parametrize("name", ["lvl_3", "lvl_5", "lvl_6", "lvl_7", "lvl_9", "lvl_10"])
def test_builtin_lengths_match_a_plain_breadth_first_search(name: str) -> None:
    world, state = from_level(name)
    assert solve(world, state).steps == _plain_bfs(world, state)


@pytest.mark.parametrize("name", sorted(UNPROVEN))
def test_the_largest_levels_get_a_flagged_plan_quickly(name: str) -> None:
    plan = solve_level(name)
    assert plan.actions is not None and _reaches_goal(name, None, plan.actions)
    assert not plan.optimal and "not proven optimal" in plan.reason
    assert 0 < plan.lower_bound <= len(plan.actions)
    # the best plans known (55 on lvl_13a: no beam of width up to 100,000 finds a shorter one;
    # 52 on lvl_13b, proven optimal by prove=True): the "estimate" beam order finds the 55,
    # the "progress" order alone only 57
    assert len(plan.actions) == {"lvl_13a": 55, "lvl_13b": 52}[name]


def test_every_beam_order_gives_valid_plans_never_shorter_than_the_optimum() -> None:
    rng = random.Random(7)
    checked = fallbacks = 0
    solved = dict.fromkeys(BEAM_ORDERS, 0)
    while checked < 40:
        level = random_level(rng, 6, 6)
        world, state = from_level(level)
        best = _plain_bfs(world, state)
        if best is None or best == 0:
            continue
        checked += 1
        for order in BEAM_ORDERS:
            actions, _, _ = Search(world).bounded(state, 60, beam=3, order=order)
            if actions is not None:
                solved[order] += 1
                assert len(actions) >= best, order
                assert world.is_goal(run(world, state, actions)[-1]), order
        fallback = solve(world, state, max_configs=1, beam=3)
        if fallback.actions is not None and not fallback.optimal:
            fallbacks += 1
            assert fallback.lower_bound <= best <= len(fallback.actions)
    # the checks above must have had something to check (measured: 40 and 40 solved, 18 fallbacks)
    assert min(solved.values()) >= 30 and fallbacks >= 10, (solved, fallbacks)


@pytest.mark.parametrize(("width", "height", "count"), [(6, 6, 150), (7, 6, 60)])
def test_random_small_levels_match_a_plain_breadth_first_search(
    width: int, height: int, count: int
) -> None:
    solved = unsolvable = 0
    for k in range(count):
        level = random_level(random.Random(1000 + k), width=width, height=height)
        env = EscGridEnv(level)
        env.reset(seed=0)
        world, state = from_env(env)
        plan = solve(world, state)
        want = _plain_bfs(world, state)
        assert plan.optimal
        assert plan.steps == want, f"level {k}: oracle {plan.steps}, BFS {want}\n{env.ascii()}"
        if plan.actions is None:
            unsolvable += 1
            assert plan.reason
        else:
            solved += 1
            assert _reaches_goal(level, 0, plan.actions), k
    assert solved >= count // 2 and unsolvable >= 5  # both outcomes are exercised


# Hand-made levels where every shorter sequence is enumerated in the real environment.
_KEY_LEVEL = ["wwwwww", "w..k.w", "wwwwtw", "wwwwgw", "wwwwww"]
_BUTTON_LEVEL = ["wwwwwww", "w.c.p.w", "w.....w", "wwwwwdw", "wwwwwgw", "wwwwwww"]
_KEY_CRATE_LEVEL = ["wwwwwww", "w.ck..w", "w.....w", "wwwtwww", "wwwgwww", "wwwwwww"]


@pytest.mark.parametrize(
    ("rows", "expected"), [(_KEY_LEVEL, 6), (_BUTTON_LEVEL, 10), (_KEY_CRATE_LEVEL, None)]
)
def test_no_shorter_plan_exists_by_exhaustive_enumeration(
    rows: list[str], expected: int | None
) -> None:
    level = level_from_rows(rows)
    plan = solve_level(level)
    assert plan.steps is not None and _reaches_goal(level, None, plan.actions or [])
    if expected is not None:
        assert plan.steps == expected
    world, start = from_level(level)
    # every sequence one step shorter (any goal-reaching prefix would show up as a goal state)
    short = plan.steps - 1
    if short <= 7:  # small enough for the real environment: 3**7 replays
        for seq in itertools.product((0, 1, 2), repeat=short):
            assert not _reaches_goal_anywhere(level, seq)
    else:  # the simulator (itself checked against the environment) enumerates them
        assert not _any_sequence_reaches(world, start, short)


def _reaches_goal_anywhere(level: object, seq: tuple[int, ...]) -> bool:
    env = make(level)  # type: ignore[arg-type]
    env.reset(seed=0)
    return any(env.step(action)[2] for action in seq)


def _any_sequence_reaches(world: World, state: State, depth: int) -> bool:
    if world.is_goal(state):
        return True
    if depth == 0:
        return False
    return any(_any_sequence_reaches(world, step(world, state, a), depth - 1) for a in (0, 1, 2))


def test_unsolvable_levels_return_none_with_a_reason() -> None:
    no_key = solve_level(level_from_rows(["wwwwww", "w....w", "wwwwtw", "wwwwgw", "wwwwww"]))
    assert no_key.actions is None and no_key.optimal
    assert no_key.reason.startswith("no action sequence reaches the goal")
    walled = solve_level(level_from_rows(["wwwwww", "w....w", "wwwwww", "wwwwgw", "wwwwww"]))
    assert walled.actions is None and "walls" in walled.reason
    # a crate jammed in the only corridor, against the goal's door
    jammed = solve_level(level_from_rows(["wwwwwww", "w.c.ddg", "wwwwwww"]))
    assert jammed.actions is None and jammed.reason.startswith("no action sequence")
    # solvable in the relaxed world but not for real: the crate swallows the key and can never be
    # pushed down into the door, so the exact search has to exhaust every state
    boxed = solve_level(level_from_rows(["wwwwwww", "w.ck..w", "wwwwtww", "wwwwgww"]))
    assert boxed.actions is None and "every reachable state" in boxed.reason


def test_step_limit_and_budget_fallback() -> None:
    world, state = from_level("lvl_1")
    capped = solve(world, state, step_limit=13)
    assert capped.actions is None and "13" in capped.reason
    world, state = from_level("lvl_12")
    fallback = solve(world, state, max_configs=50, beam=500)
    assert fallback.actions is not None and not fallback.optimal
    assert fallback.lower_bound <= 40 <= len(fallback.actions)
    assert _reaches_goal("lvl_12", None, fallback.actions)


def test_optimal_steps_caches_in_memory_and_on_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "oracle.json"
    monkeypatch.setenv("ESCAGENT_ORACLE_CACHE", str(cache))
    monkeypatch.setattr(oracle, "_MEMORY", {})
    assert optimal_steps("lvl_3_rand", 4) == solve_level("lvl_3_rand", 4).steps
    assert optimal_steps("lvl_5") == 14
    stored = json.loads(cache.read_text())
    assert len(stored) == 2
    # a fresh process reads the disk: poison the solver to prove it is not called
    monkeypatch.setattr(oracle, "_MEMORY", {})
    monkeypatch.setattr(oracle, "solve_level", lambda *a, **k: pytest.fail("recomputed"))
    assert optimal_steps("lvl_5") == 14
    assert oracle_steps("lvl_5").optimal
    # non-random levels ignore the seed; random ones need it; a broken cache file only costs a
    # recomputation
    assert optimal_steps("lvl_5", 99) == 14
    with pytest.raises(ValueError, match="give the episode's seed"):
        optimal_steps("lvl_5_rand")
    monkeypatch.undo()
    monkeypatch.setenv("ESCAGENT_ORACLE_CACHE", str(cache))
    monkeypatch.setattr(oracle, "_MEMORY", {})
    cache.write_text("{not json")
    assert optimal_steps("lvl_1") == 14


def test_prove_settles_a_plan_past_the_budget() -> None:
    world, state = from_level("lvl_12")
    # beam width 20 finds nothing, 80 a 47-step plan, 500 the optimum: the proof search
    # settles each case
    for beam in (20, 80, 500):
        proven = solve(world, state, max_configs=50, beam=beam, prove=True)
        assert proven.optimal and proven.steps == 40 == proven.lower_bound, beam
        assert _reaches_goal("lvl_12", None, proven.actions or [])


def test_prove_upgrades_a_cached_upper_bound(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("ESCAGENT_ORACLE_CACHE", str(tmp_path / "oracle.json"))
    monkeypatch.setattr(oracle, "_MEMORY", {})
    monkeypatch.setattr(oracle, "DEFAULT_MAX_CONFIGS", 50)
    monkeypatch.setattr(oracle, "DEFAULT_BEAM", 80)
    rough = oracle_steps("lvl_12")
    assert not rough.optimal and rough.steps == 47
    proven = oracle_steps("lvl_12", prove=True)
    assert proven.optimal and proven.steps == 40
    monkeypatch.setattr(oracle, "_MEMORY", {})
    assert oracle_steps("lvl_12") == proven  # from disk, without searching again
