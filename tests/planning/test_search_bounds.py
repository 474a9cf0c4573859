"""The oracle's faster bound schedule and the depth-free reachability decide exactly what the
plain procedures decide.

``Search.solve`` gallops and bisects over the bounds instead of searching each in turn, and the
generator's necessity proofs ask :func:`reaches_goal` before the exact search; both rest on
monotonicity arguments, checked here against the plain procedures on many small random levels
(with few bounds searched in turn and small budgets, so that every branch runs)."""

from __future__ import annotations

import random

import pytest
from escagent.levels.generate import Spec, draw, inert_world, parse_mechanics

from escagent.planning import search as search_module
from escagent.planning.reach import reaches_goal
from escagent.planning.search import BudgetExceeded, Search
from escagent.planning.simulator import State, from_level

from .planning_levels import random_level


def _in_turn(search: Search, state: State, bounds: list[int], budget: int) -> tuple:
    """The plain schedule: each bound in turn until one decides."""
    for bound in bounds:
        try:
            actions, dropped, configs = search.bounded(state, bound, max_configs=budget)
        except BudgetExceeded:
            return ("budget", bound)
        if actions is not None:
            return ("plan", bound, actions, configs)
        if not dropped:
            return ("exhausted", configs)  # every later bound searches the same states
    return ("limit", bounds[-1], configs)


def _fast(search: Search, state: State, bounds: list[int], budget: int) -> tuple:
    bound, got = search._first_decided(state, bounds, budget)
    if got is None:
        return ("budget", bound)
    actions, dropped, configs = got
    if actions is not None:
        return ("plan", bound, actions, configs)
    return ("exhausted", configs) if not dropped else ("limit", bound, configs)


@pytest.mark.parametrize("linear", [0, 1, 3])
def test_galloping_decides_at_the_same_bound_as_bounds_in_turn(
    linear: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(search_module, "LINEAR_BOUNDS", linear)
    seen: set[str] = set()
    for k in range(50):
        level = random_level(random.Random(500 + k), width=7, height=6)
        world, state = from_level(level)
        h0 = Search(world).h(state)
        if h0 >= 30:
            continue
        bounds = [*range(h0, 30, 1), 30]
        for budget in (4, 40, 10_000):
            want = _in_turn(Search(world), state, bounds, budget)
            got = _fast(Search(world), state, bounds, budget)
            assert got == want, (k, budget)
            seen.add(want[0])
    assert seen == {"plan", "budget", "exhausted", "limit"}  # every outcome was compared


def test_solve_keeps_its_plans() -> None:
    """Plans of levels that need many bounds are the ones the bounds in turn give."""
    for k in range(40):
        level = random_level(random.Random(2000 + k), width=7, height=7)
        world, state = from_level(level)
        plan = Search(world).solve(state, grow=1)
        h0 = Search(world).h(state)
        if plan.actions is None or h0 >= 1 << 30:
            continue
        bounds = [*range(h0, world.max_steps, 1), world.max_steps]
        want = _in_turn(Search(world), state, bounds, 20_000)
        assert want[0] == "plan" and plan.actions == want[2] and plan.bound == want[1], k


def test_reachability_agrees_with_the_exhaustive_bounded_search() -> None:
    reached = unreached = 0
    for k in range(150):
        level = random_level(random.Random(3000 + k), width=7, height=6)
        world, state = from_level(level)
        search = Search(world)
        goal, configs = reaches_goal(search, state)
        found, _, touched = Search(world).bounded(state, world.max_steps)
        assert goal == (found is not None), k
        if goal:
            reached += 1
        else:
            unreached += 1
            assert configs == touched, k  # the same states, without depth layers
    assert reached > 30 and unreached > 20  # measured: 124 and 26


@pytest.mark.parametrize(
    "mechanics", ["crate_button,key_keydoor", "keycrate_creation,keycrate_duplication"]
)
def test_reachability_agrees_on_inert_generated_worlds(mechanics: str) -> None:
    spec = Spec(parse_mechanics(mechanics), 9, 9, distractors=False)
    checked = 0
    for index in range(12):
        level, _ = draw(spec, 3, index)
        if level is None:
            continue
        for mechanic in level.discoveries:
            world, state = inert_world(level, mechanic)
            goal, _ = reaches_goal(Search(world), state)  # type: ignore[arg-type]
            found, _, _ = Search(world).bounded(state, level.max_steps)  # type: ignore[arg-type]
            assert goal == (found is not None) and not goal, (index, mechanic)
            checked += 1
    assert checked >= 6


def test_a_search_shares_tables_only_with_its_own_layout() -> None:
    spec = Spec(parse_mechanics("key_keydoor"), 9, 9)
    level, _ = draw(spec, 1, 0)
    assert level is not None
    world, state = from_level(level)
    real = Search(world)
    real.solve(state)
    inert, _ = inert_world(level, level.discoveries[0])
    shared = Search(inert, tables_from=real)  # type: ignore[arg-type]
    assert shared._tables is real._tables and shared.h(state) == real.h(state)
    other, _ = from_level(random_level(random.Random(1), width=9, height=9))
    with pytest.raises(ValueError, match="another layout"):
        Search(other, tables_from=real)
