"""The key guard of the explorer's ``direct`` strategy: which tests may spend the level's only key,
which of those leave it in a crate no push could carry into a door, and the fallback order's
push into a useful only key asked last."""

from __future__ import annotations

from escagent.env import make
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.memory.rules import parse_rule

from escagent.planning.believed import CODE, FLOOR, Belief, Geometry, Model, Move, Push, Walk
from escagent.planning.keyguard import (
    door_feeders,
    key_opens_here,
    key_spent,
    key_wedged,
    only_key,
)
from escagent.planning.probes import TestOrder

from .planning_levels import level_from_rows

#: Two crates in a column against the frame's right side, a cyan door below them: only a push
#: from above could carry the lower one into the door, and the upper one stands there.
CORNER = [
    "wwwwwwww",
    "w......w",
    "w.....cw",
    "w.....cw",
    "w.....tw",
    "wg.....w",
    "wwwwwwww",
]
#: Two crates side by side in the open, a cyan door below and right of them.
OPEN = [
    "wwwwwwww",
    "w......w",
    "w......w",
    "w..cc..w",
    "w....t.w",
    "wg.....w",
    "wwwwwwww",
]
W = 8
DOWN, RIGHT = 1, 0


def _state(rows: list[str], carrying: str | None = None) -> tuple[Model, Belief]:
    env = make(level_from_rows(rows))
    env.reset(seed=0)
    model = Model(Geometry.of(env.width, env.height), Knowledge.of([]))  # an empty memory
    b = Belief.of(snapshot(env))
    return model, Belief(b.cells, b.under, b.agent, carrying)


def _push(model: Model, cell: int, d: int) -> Move:
    return Move(cell, d, model.geo.step[(d + 2) % 4][cell])


def test_a_key_spent_into_a_crate_against_the_frame_is_wedged() -> None:
    model, b = _state(CORNER, carrying="yellow")
    top = 2 * W + 6
    # pushed down into the crate below: neither the mover nor that crate can ever be pushed
    # into the door, whichever takes the key
    assert key_wedged(model, Push("orange", "orange", "yellow"), b, _push(model, top, DOWN))
    live = door_feeders(model, b.cells)
    assert 4 * W + 5 in live  # left of the door, the agent behind it on the floor
    assert 5 * W + 6 not in live  # below it the agent would have to stand on the frame
    assert 3 * W + 6 not in live  # above it the agent would have to stand on the upper crate


def test_the_same_push_in_the_open_is_not_wedged() -> None:
    model, b = _state(OPEN, carrying="yellow")
    left = 3 * W + 3
    push = Push("orange", "orange", "yellow")
    assert key_spent(model, push, b, _push(model, left, RIGHT))
    assert not key_wedged(model, push, b, _push(model, left, RIGHT))
    rows = [*OPEN]
    rows[4] = "w......w"  # no door at all: nothing a key crate could open
    model, b = _state(rows, carrying="yellow")
    assert key_wedged(model, push, b, _push(model, left, RIGHT))


def test_a_spare_key_in_the_level_is_not_spent() -> None:
    rows = [*CORNER]
    rows[4] = "w.k...tw"
    model, b = _state(rows, carrying="yellow")
    move = _push(model, 2 * W + 6, DOWN)
    assert not key_spent(model, Push("orange", "orange", "yellow"), b, move)
    assert not key_wedged(model, Push("orange", "orange", "yellow"), b, move)


def test_the_only_key_and_the_pushes_into_it() -> None:
    rows = [*OPEN]
    rows[3] = "w..ck..w"  # the crate's right neighbour is the key
    model, b = _state(rows)
    key = 3 * W + 4
    assert only_key(b) == key
    into = _push(model, 3 * W + 3, RIGHT)
    assert key_spent(model, Push("orange", "yellow", None), b, into)
    assert key_spent(model, Walk("orange", None), b, into)  # the walk may push the crate on
    assert not key_spent(model, Walk("grey", None), b, into)  # grey is no crate colour
    assert not key_wedged(model, Push("orange", "yellow", None), b, into)  # the door is near
    cells = bytearray(b.cells)
    cells[5 * W + 4] = CODE["yellow"]  # a second key
    assert only_key(Belief(bytes(cells), b.under, b.agent, None)) == -1
    assert only_key(Belief(b.cells, b.under, b.agent, "yellow")) == -1


def test_the_fallback_order_asks_the_push_into_a_useful_only_key_last() -> None:
    rows = [*OPEN]
    rows[3] = "w..ck..w"  # a cyan door below, which the key is known to open
    model, b = _state(rows)
    assert not key_opens_here(model, b)
    rules = [
        "goal(green)",
        "blocks(grey)",
        "blocks(cyan)",
        "pushable(orange)",
        "push(orange into grey) -> blocked",
        "pickup(yellow)",
        "opens(carrying yellow, cyan)",
    ]
    knows = Model(model.geo, Knowledge.of(map(parse_rule, rules)))
    assert key_opens_here(knows, b)
    absorb = Push("orange", "yellow", None)
    plain = TestOrder().next_test(knows, b)
    assert plain is not None and plain.key == absorb  # the survey's order: before carrying
    guarded = TestOrder(key_guard=True).next_test(knows, b)
    assert guarded is not None and guarded.key not in (None, absorb), guarded.key
    cells = bytearray(b.cells)
    cells[4 * W + 5] = FLOOR  # no door left for the key: nothing to keep it for
    assert not key_opens_here(knows, Belief(bytes(cells), b.under, b.agent, None))
