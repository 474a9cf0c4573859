"""The advisor behind the discovery agent's ``[Safe experiment]`` section, on hand-made states
with given verified rules (``escagent.planning.advice``)."""

from __future__ import annotations

from escagent.env import make
from escagent.levels import Level, parse_level
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.memory.rules import parse_rule

from escagent.planning.advice import Advisor, fatal_test
from escagent.planning.believed import Belief, Geometry, Model
from escagent.planning.hypotheses import fatal_outcomes
from escagent.planning.probes import TestOrder

GAP_ROWS = ["wwwwwwww", "w......w", "w..c...w", "wwwfwwww", "wwg..www", "wwwwwwww"]


def level(rows: list[str], start: str = "1, 1", direction: str = "right") -> Level:
    head = f"name: t\nstart: {start}\ndirection: {direction}\nmax_steps: 300\ngrid:\n"
    return parse_level(head + "\n".join(rows) + "\n")


def _env(lv: Level):  # type: ignore[no-untyped-def]
    env = make(lv)
    env.reset(seed=0)
    return env


def test_the_walk_that_pushes_a_crate_into_the_gap_is_unsafe() -> None:
    """Walking down into an unknown crate above the only gap: ``fatal_outcomes`` predicts no
    state for the push into brown that ``pushable`` would make, so it calls the walk safe;
    ``fatal_test`` checks that push's own outcomes and finds the one that loses the level."""
    env = _env(level(GAP_ROWS, "3, 1", "down"))
    belief = Belief.of(snapshot(env))
    model = Model(Geometry.of(env.width, env.height), Knowledge.of([]))
    found = TestOrder().next_test(model, belief)
    assert found is not None and found.key is not None
    assert found.key.text == "walk orange floor" and found.moves[-1].d == 1  # the naive test
    move = found.moves[-1]
    assert fatal_outcomes(model, belief, move, found.key, 300, belief) == []
    fatal = fatal_test(model, belief, move, found.key, 300, belief)
    assert [[r.text for r in o] for o in fatal] == [["pushable(orange)", "push(orange onto brown)"]]


def test_last_resort_is_named_on_every_turn_while_no_safe_test_is_left() -> None:
    """The crate already moved aside: the only test left, walking into the brown gap, may push
    a brown crate where the goal cannot be reached; the advice says so on each turn, also after
    the agent walked elsewhere."""
    rows = [*GAP_ROWS]
    rows[2] = "w...c..w"
    rules = [parse_rule(t) for t in ("blocks(grey)", "pushable(orange)",
                                     "push(orange into grey) -> blocked")]  # fmt: skip
    env = _env(level(rows))
    advisor = Advisor(env.width, env.height)
    first = advisor.advise(snapshot(env), rules)
    assert first.kind == "last_resort" and first.test == "walk brown floor"
    assert "No safe test is left" in first.plan_text()
    env.step(1)  # turn right, walk down one cell: off the plan's start
    env.step(2)
    again = advisor.advise(snapshot(env), rules)
    assert again.kind == "last_resort" and again.test == "walk brown floor"


def test_the_plan_is_carried_on_while_followed() -> None:
    env = _env(level(GAP_ROWS))
    advisor = Advisor(env.width, env.height)
    first = advisor.advise(snapshot(env), [])
    assert first.searched and first.kind == "test"
    env.step(0)  # turning in place keeps the agent on the plan: nothing is searched
    same = advisor.advise(snapshot(env), [])
    assert not same.searched and same.test == first.test and same.test_words == first.test_words
    other = advisor.advise(snapshot(env), [parse_rule("blocks(grey)")])  # the memory changed
    assert other.searched
