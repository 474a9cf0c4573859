"""The flood-fill proof that no verified plan reaches the goal yet
(:mod:`escagent.planning.goalreach`): what it proves on lvl_5, and that it never claims a goal an
exhaustive search reaches (random small rooms, every state a ``direct`` episode checks)."""

from __future__ import annotations

import random

import pytest
from escagent.env import make
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.memory.rules import parse_rule

from escagent.agents.explorer import ExplorerAgent
from escagent.planning import direct
from escagent.planning.believed import Belief, Geometry, Model, SearchStats, search
from escagent.planning.goalreach import changeable_colours, goal_out_of_reach

from .planning_levels import random_level


def _lvl_5(rules: list[str]) -> tuple[Model, Belief]:
    env = make("lvl_5")
    env.reset(seed=0)
    model = Model(Geometry.of(env.width, env.height), Knowledge.of(map(parse_rule, rules)))
    return model, Belief.of(snapshot(env))


def test_the_ring_is_a_wall_until_a_way_through_is_verified() -> None:
    # lvl_5: the agent inside a brown ring, the goal outside behind a cyan key door
    assert goal_out_of_reach(*_lvl_5([]))
    assert goal_out_of_reach(*_lvl_5(["blocks(cyan)", "pickup(yellow)"]))
    assert not goal_out_of_reach(*_lvl_5(["passable(brown)"]))
    assert not goal_out_of_reach(*_lvl_5(["opens(carrying yellow, cyan)"]))


def test_changeable_colours_are_those_a_verified_rule_can_clear() -> None:
    k = Knowledge.of(
        map(
            parse_rule,
            [
                "blocks(blue)",
                "pushable(orange)",
                "push(orange into cyan) -> blocked",
                "push(orange into yellow) -> orange becomes purple, yellow disappears",
                "push(orange onto pink) -> blue disappears",
            ],
        )
    )
    assert changeable_colours(k) == {"orange", "yellow", "blue"}


def _claims(level_seed: int) -> list[tuple[Model, Belief]]:
    """The states a direct episode on one random room proved the goal out of reach in."""
    level = random_level(random.Random(level_seed), name=f"rand{level_seed}")
    seen: list[tuple[Model, Belief]] = []
    original = direct.goal_out_of_reach

    def spy(model: Model, belief: Belief) -> bool:
        out = original(model, belief)
        if out:
            seen.append((model, belief))
        return out

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(direct, "goal_out_of_reach", spy)
        ExplorerAgent(max_steps=150, strategy="direct").run(level, seed=0)
    return seen


def test_no_claim_is_reached_by_an_exhaustive_search() -> None:
    checked = 0
    for level_seed in range(40):
        for model, belief in _claims(level_seed):
            stats = SearchStats()
            found = search(
                model, belief, lambda k, b, m: None, goal=True, max_expansions=20_000, stats=stats
            )
            assert found is None, f"goal reached in room {level_seed}"
            checked += stats.exhausted
    assert checked >= 50  # measured: 64 claims, each against a complete search
