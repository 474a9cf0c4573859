"""The crate guard of the explorer's tests: which pushes of a crate would leave no crate that can
still reach a button (pessimistically: every colour not verified passable is a wall)."""

from __future__ import annotations

from escagent.env import make
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot

from escagent.planning.believed import CODE, FLOOR, Belief, Geometry, Model, Move, Push, Walk
from escagent.planning.spoil import CrateGuard

from .planning_levels import level_from_rows

#: One crate, one button at (2, 2); the crate at (5, 2) is lost against the top or right wall.
ROOM = [
    "wwwwwwww",
    "w......w",
    "w.p..c.w",
    "w......w",
    "wg.....w",
    "wwwwwwww",
]
CRATE = 2 * 8 + 5


def _guard(rows: list[str]) -> tuple[CrateGuard, Model, Belief]:
    env = make(level_from_rows(rows))
    env.reset(seed=0)
    model = Model(Geometry.of(env.width, env.height), Knowledge.of([]))  # an empty memory
    belief = Belief.of(snapshot(env))
    guard = CrateGuard.of(model, belief)
    assert guard is not None
    return guard, model, belief


def _walk_into_crate(model: Model, cell: int, d: int) -> Move:
    return Move(cell, d, model.geo.step[(d + 2) % 4][cell])


def test_walking_into_the_only_crate_is_refused_where_it_would_push_it_against_a_wall() -> None:
    guard, model, belief = _guard(ROOM)
    assert guard.need == 1
    ok = {
        d
        for d in range(4)
        if guard.test_ok(Walk("orange", None), belief, _walk_into_crate(model, CRATE, d))
    }
    assert ok == {1, 2}  # down and left keep a way onto the button; right and up do not
    assert not guard.test_ok(Push("orange", None, None), belief, _walk_into_crate(model, CRATE, 0))
    assert guard.test_ok(
        Walk("grey", None), belief, _walk_into_crate(model, CRATE, 0)
    )  # not a crate


def test_a_spare_crate_makes_the_same_push_safe() -> None:
    rows = [*ROOM]
    rows[3] = "w..c...w"
    guard, model, belief = _guard(rows)
    assert guard.need == 1  # one button: one of the two crates is enough
    assert guard.test_ok(Walk("orange", None), belief, _walk_into_crate(model, CRATE, 0))


def test_a_state_with_the_crate_against_the_wall_is_spoiled() -> None:
    guard, _model, belief = _guard(ROOM)
    assert not guard.spoiled(belief)
    cells = bytearray(belief.cells)
    cells[CRATE], cells[CRATE + 1] = FLOOR, CODE["orange"]
    assert guard.spoiled(Belief(bytes(cells), belief.under, belief.agent, None))


def test_a_push_into_another_colour_is_judged_with_that_cell_as_floor() -> None:
    rows = [*ROOM]
    rows[2] = "w.p..cfw"  # brown right of the crate: sliding onto it loses the crate too
    guard, model, belief = _guard(rows)
    assert not guard.test_ok(
        Push("orange", "brown", None), belief, _walk_into_crate(model, CRATE, 0)
    )
    assert guard.test_ok(Push("orange", "grey", None), belief, _walk_into_crate(model, CRATE, 3))


def test_no_button_no_guard() -> None:
    env = make(level_from_rows(["wwwww", "w.c.w", "w..gw", "wwwww"]))
    env.reset(seed=0)
    model = Model(Geometry.of(env.width, env.height), Knowledge.of([]))
    assert CrateGuard.of(model, Belief.of(snapshot(env))) is None
