"""The colour-count proof that a test situation cannot come up (:mod:`escagent.planning.reachable`):
what it proves on lvl_9's filled memory, and that it never claims a situation an exhaustive search
reaches (random small rooms, every knowledge state an explorer episode passes through)."""

from __future__ import annotations

import random
from collections.abc import Callable

import pytest
from escagent.env import make
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.memory.rules import parse_rule

from escagent.agents.explorer import ExplorerAgent
from escagent.planning import probes
from escagent.planning.believed import (
    Belief,
    Model,
    Move,
    Press,
    Push,
    SearchStats,
    Situation,
    Walk,
    search,
)
from escagent.planning.reachable import unreachable

from .planning_levels import random_level

#: What three explorer episodes verify on lvl_9 (seed 0): the memory its re-runs start from.
LVL_9_MEMORY = [
    "goal(green)",
    "pushable(orange)",
    "push(orange onto brown)",
    "push(orange onto pink)",
    "push(orange into blue) -> blocked",
    "push(orange into cyan) -> blocked",
    "push(orange into orange) -> blocked",
    "push(orange into orange, carrying yellow) -> orange becomes purple, agent loses yellow",
    "push(orange into purple) -> blocked",
    "push(orange into yellow) -> orange becomes purple, yellow disappears",
    "push(orange onto pink) -> blue disappears",
    "push(orange off pink) -> blue reappears",
    "pushable(purple)",
    "push(purple onto brown)",
    "push(purple into orange) -> orange becomes purple",
    "push(purple into purple) -> blocked",
    "passable(pink)",
    "blocks(blue)",
    "blocks(carrying yellow, blue)",
    "pickup(yellow)",
    "blocks(cyan)",
    "opens(carrying yellow, cyan)",
    "passable(brown)",
]


def test_on_lvl_9_the_key_crate_never_meets_the_only_key() -> None:
    env = make("lvl_9")
    env.reset(seed=0)
    k = Knowledge.of(map(parse_rule, LVL_9_MEMORY))
    belief = Belief.of(snapshot(env))
    never = {
        Push("purple", "yellow", None),  # purple is made by using up the one key
        Walk("yellow", "yellow"),  # a second key while carrying the first
        Push("orange", "purple", "yellow"),
        Push("purple", "orange", "yellow"),
        Press("purple", "pink"),  # the push onto pink is itself untested: it comes up first
    }
    maybe = {Push("purple", "pink", None), Push("purple", "cyan", None), Walk("cyan", None)}
    assert unreachable(k, belief, never | maybe) == never


def test_a_key_in_hand_and_a_crate_that_takes_it() -> None:
    env = make("lvl_9")
    env.reset(seed=0)
    belief = Belief.of(snapshot(env))
    k = Knowledge.of(map(parse_rule, ["pushable(orange)", "pickup(yellow)"]))
    # nothing verified makes purple yet: no purple crate can be pushed, but the key can be carried
    assert unreachable(k, belief, {Push("purple", None, None), Walk("blue", "yellow")}) == {
        Push("purple", None, None)
    }
    assert unreachable(k, belief, set()) == set()


def _claims(level_seed: int) -> list[tuple[Model, Belief, Situation]]:
    """The situations proved unreachable at every test choice of one explorer episode."""
    level = random_level(random.Random(level_seed), name=f"rand{level_seed}")
    seen: list[tuple[Model, Belief, Situation]] = []
    original = probes.TestOrder.next_test

    def spy(order: probes.TestOrder, model: Model, belief: Belief) -> object:
        wanted = probes.possible_situations(model, belief)
        seen.extend((model, belief, s) for s in unreachable(model.k, belief, wanted))
        return original(order, model, belief)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(probes.TestOrder, "next_test", spy)
        ExplorerAgent(max_steps=150).run(level, seed=0)
    return seen


def _only(s: Situation) -> Callable[[Situation, Belief, Move], tuple[int, int] | None]:
    return lambda key, b, m: (0, 0) if key == s else None


def test_no_claim_is_reached_by_an_exhaustive_search() -> None:
    checked = 0
    for level_seed in range(40):
        for model, belief, s in _claims(level_seed):
            stats = SearchStats()
            found = search(model, belief, _only(s), max_expansions=20_000, stats=stats)
            assert found is None, f"{s.text} reached in room {level_seed}"
            checked += stats.exhausted
    assert checked >= 200  # the proof was exercised, each claim against a complete search
