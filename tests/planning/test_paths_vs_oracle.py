"""The path planner and the ``skills`` compiler agree with the oracle where the belief is the truth.

On levels without objects (walls, false walls, floor, goal) walking is all there is, so a believed
world that knows brown is passable is the true world, and ``go_to(goal)`` must compile to exactly
the oracle's optimal number of steps, and reach the goal when executed.
"""

from __future__ import annotations

import random

import pytest
from escagent.env import EscGridEnv, make
from escagent.levels import Level, parse_level

from escagent.planning.actions import BelievedWorld, Skill, get_interface
from escagent.planning.oracle import solve
from escagent.planning.paths import avoiding, plan_path
from escagent.planning.simulator import from_env

BROWN = BelievedWorld(passable=frozenset({"brown"}))


def _object_free_level(rng: random.Random, width: int = 9, height: int = 8) -> Level:
    rows = [[rng.choice("....wf") for _ in range(width)] for _ in range(height)]
    rows[0][0] = "."
    rows[rng.randrange(1, height)][rng.randrange(1, width)] = "g"
    grid = "\n".join("".join(r) for r in rows)
    return parse_level(f"name: walk\nstart: 0, 0\ndirection: down\ngrid:\n{grid}\n")


@pytest.mark.parametrize(
    ("name", "seed"), [("lvl_1", None), ("lvl_2", None)] + [("lvl_1_rand", s) for s in range(4)]
)
def test_go_to_the_goal_compiles_to_the_optimal_length(name: str, seed: int | None) -> None:
    env = make(name)
    env.reset(seed=seed)
    assert env.goal_pos is not None
    optimum = solve(*from_env(env)).steps
    gx, gy = env.goal_pos
    steps, invalid = get_interface("skills").compile([Skill(skill="go_to", x=gx, y=gy)], env, BROWN)
    assert invalid == [] and len(steps) == optimum
    terminated = False
    for planned in steps:
        terminated = bool(env.step(planned.action)[2])
    assert terminated


def test_plan_path_matches_the_oracle_on_random_object_free_levels() -> None:
    checked = unreachable = 0
    for k in range(40):
        level = _object_free_level(random.Random(k))
        env = EscGridEnv(level)
        env.reset(seed=0)
        plan = solve(*from_env(env))
        rows = level.grid
        result = plan_path(
            (0, 0, level.direction),
            level.cells("g"),
            lambda x, y, rows=rows: rows[y][x] in ".f",
            level.width,
            level.height,
        )
        if plan.actions is None:
            unreachable += 1
            assert not result.ok and result.reason
        else:
            checked += 1
            assert result.actions is not None and len(result.actions) == plan.steps, k
    assert checked >= 20 and unreachable >= 1


def test_plan_path_over_a_set_of_blocked_cells() -> None:
    wall = [(2, y) for y in range(4)]  # column 2 blocked except its bottom cell (2, 4)
    result = plan_path((0, 0, 0), [(4, 0)], avoiding(wall), 5, 5)
    # down 4, right 4, up 4 (turns: right, left, left)
    assert result.actions == [1, 2, 2, 2, 2, 0, 2, 2, 2, 2, 0, 2, 2, 2, 2]
    assert result.end == (4, 0, 3)
    sealed = plan_path((0, 0, 0), [(4, 0)], avoiding([*wall, (2, 4)]), 5, 5)
    assert not sealed.ok and "(4,0)" in sealed.reason
