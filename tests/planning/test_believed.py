"""The believed-world planner: what counts as a test, what the knowledge predicts, which test the
explorer's order picks first."""

from __future__ import annotations

from escagent.env import make
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.memory.rules import parse_rule

from escagent.planning.believed import (
    CODE,
    Belief,
    Geometry,
    Model,
    Move,
    Press,
    Push,
    Release,
    Walk,
    search,
)
from escagent.planning.probes import TestOrder, possible_situations

from .planning_levels import level_from_rows

ROOM = [
    "wwwwwww",
    "w.....w",
    "w..c..w",
    "w.....w",
    "w....gw",
    "wwwwwww",
]


def _world(rows: list[str], rules: list[str]) -> tuple[Model, Belief]:
    env = make(level_from_rows(rows))
    env.reset(seed=0)
    model = Model(Geometry.of(env.width, env.height), Knowledge.of(map(parse_rule, rules)))
    return model, Belief.of(snapshot(env))


def test_situations_name_themselves_as_records_do() -> None:
    assert Walk("yellow", None).text == "walk yellow floor"
    assert Push("orange", None, None).text == "push orange floor floor"
    assert Push("orange", "pink", "yellow").text == "push orange pink yellow"
    assert Press("orange", "pink").text == "press orange pink"
    assert Release("orange", "pink").text == "release orange pink"
    assert len({Walk("grey", None), Walk("grey", None), Walk("grey", "yellow")}) == 2


def test_nothing_known_every_colour_is_a_walk_test() -> None:
    model, belief = _world(ROOM, [])
    assert possible_situations(model, belief) == {
        Walk("grey", None),
        Walk("orange", None),
        Walk("green", None),
    }
    found = TestOrder().next_test(model, belief)
    assert found is not None and found.key in {Walk("grey", None), Walk("orange", None)}
    assert len(found.moves) == 1 and found.predicted == [None]


def test_a_pushable_crate_offers_pushes_and_the_goal_is_planned_through_known_floor() -> None:
    model, belief = _world(ROOM, ["pushable(orange)", "blocks(grey)", "goal(green)"])
    situations = possible_situations(model, belief)
    assert Push("orange", "grey", None) in situations
    assert Push("orange", None, None) not in situations  # pushable(orange): onto floor is known
    plan = TestOrder().goal_plan(model, belief)
    assert plan is not None and plan.goal and plan.key == Walk("green", None)
    assert search(model, belief, lambda key, b, m: None) is None  # no wanted test: no plan


def test_a_test_that_showed_nothing_is_wanted_again_elsewhere() -> None:
    """Walking into a crate at the grid's edge moves nothing and verifies nothing: the walk is
    asked again at another instance (a few times at most), never at that one."""
    model, belief = _world(ROOM, ["blocks(grey)"])
    order = TestOrder()
    key = Walk("orange", None)
    crate = belief.cells.index(CODE["orange"])
    moves = [Move(crate, d, model.geo.step[(d + 2) % 4][crate]) for d in range(4)]
    order.tried.add(key)
    assert order.showed_nothing(model, key, belief, moves[0], belief)
    assert key not in order.tried and (key, belief.cells, moves[0]) in order.void
    found = order.next_test(model, belief)
    assert found is not None and found.key == key and found.moves[-1] != moves[0]
    for m in moves[1:3]:
        order.tried.add(key)
        assert order.showed_nothing(model, key, belief, m, belief)
    order.tried.add(key)
    assert not order.showed_nothing(model, key, belief, moves[3], belief)  # three retries at most
    moved = Belief(bytes(reversed(belief.cells)), belief.under, belief.agent, None)
    assert not TestOrder().showed_nothing(model, key, belief, moves[0], moved)  # it did something
    known = Model(model.geo, Knowledge.of([parse_rule("pushable(orange)")]))
    assert "pushable(orange)" in {r.text for r in known.k.rules}
    assert not TestOrder().showed_nothing(known, key, belief, moves[0], belief)  # it verified
