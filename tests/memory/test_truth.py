"""The truth table, the percept and induction agree with the real environment, situation by
situation, on crafted levels; and the evidence is sound: it never confirms a false rule nor
contradicts a true one."""

from __future__ import annotations

import itertools

import pytest
from escagent.levels import parse_level
from escagent.memory import Rule, RuleKind, evidence, holds, induce
from escagent.memory.truth import push_outcome, walk_outcome

from escagent import vocab

from .memory_helpers import TWO_BUTTONS, corridor, play

COLOUR = vocab.COLOUR_OF_LETTER
WALK_LETTERS = "wgfpdkt"
PUSH_TARGETS = ".wgfpdDktcK"
F, L, R = 2, 0, 1


def _candidates(colour: str, target: str | None) -> list[Rule]:
    """Rules whose situation could be this walk or push (a broad enumeration)."""
    out: list[Rule] = []
    small = (None, "orange", "purple", "yellow")
    for carrying in (None, "yellow"):
        out.append(Rule(kind=RuleKind.BLOCKS, colour=colour, carrying=carrying))
        if carrying:
            out.append(Rule(kind=RuleKind.OPENS, colour=colour, carrying=carrying))
    for kind in (RuleKind.GOAL, RuleKind.PASSABLE, RuleKind.PICKUP, RuleKind.PUSHABLE):
        out.append(Rule(kind=kind, colour=colour))
    if target is not None and target != "edge":
        out.append(Rule(kind=RuleKind.SLIDES, colour=colour, target=target))
        for carrying, becomes, tb, gone, loses in itertools.product(
            (None, "yellow"), small, small, (False, True), (False, True)
        ):
            if (tb and gone) or (loses and not carrying):
                continue
            out.append(
                Rule(
                    kind=RuleKind.PUSH,
                    colour=colour,
                    target=target,
                    carrying=carrying,
                    becomes=becomes,
                    target_becomes=tb,
                    target_disappears=gone,
                    loses_key=loses,
                )
            )
    return out


def _check_sound(contacts_, level) -> None:
    for c in contacts_:
        target = c.target if c.kind == "push" else None
        for rule in _candidates(c.colour, target):
            verdict = evidence(rule, c)
            if verdict == 1:
                assert holds(rule, level), f"{c.describe()} confirms false {rule}"
            elif verdict == -1:
                assert not holds(rule, level), f"{c.describe()} contradicts true {rule}"


@pytest.mark.parametrize("carrying", [False, True])
@pytest.mark.parametrize("letter", list(WALK_LETTERS))
def test_walk_into_every_colour(letter: str, carrying: bool) -> None:
    level = corridor(("k" if carrying else "") + letter)
    steps = play(level, [F, F] if carrying else [F])
    walk = [c for c in steps[-1] if c.kind == "walk"]
    assert len(walk) == 1
    c = walk[0]
    assert c.colour == COLOUR[letter]
    assert c.carrying == ("yellow" if carrying else None)
    assert c.outcome == walk_outcome(c.colour, c.carrying)
    for rule in induce(c):
        assert holds(rule, level), rule
    _check_sound(steps[-1], level)


@pytest.mark.parametrize("carrying", [False, True])
@pytest.mark.parametrize("target", [*PUSH_TARGETS, "edge"])
@pytest.mark.parametrize("crate", ["c", "K"])
def test_push_into_every_colour(crate: str, target: str, carrying: bool) -> None:
    key = "k" if carrying else ""
    if target == "edge":
        row = (key + crate).rjust(12 - 2, ".")
        level = corridor(row)
        actions = [F] * (len(row) - len(crate) + 1)
    else:
        level = corridor(key + crate + target, top="....d" if target == "p" else "")
        actions = [F, F] if carrying else [F]
    steps = play(level, actions)
    push = [c for c in steps[-1] if c.kind == "push"]
    assert len(push) == 1, steps[-1]
    c = push[0]
    expected = push_outcome(c.colour, None if target in ".D" else c.target, c.carrying)
    assert expected is not None
    assert c.target == (None if target in ".D" else "edge" if target == "edge" else COLOUR[target])
    assert (c.moved, c.becomes, c.target_becomes, c.target_disappears, c.loses_key) == (
        expected.moved,
        expected.becomes,
        expected.target_becomes,
        expected.target_disappears,
        expected.loses_key,
    )
    for rule in [r for x in steps[-1] for r in induce(x)]:
        assert holds(rule, level), rule
    _check_sound(steps[-1], level)


def test_press_and_release_one_button() -> None:
    level = corridor("c.p...", top="......d")
    # push the crate onto the button (press), then off it (release)
    steps = play(level, [F, F, F])
    press = next(c for c in steps[1] if c.kind == "push")
    assert press.target == "pink" and press.covers_all and press.vanished == {(6, 0)}
    rules = {r.text for r in induce(press)}
    assert {
        "push(orange onto pink)",
        "push(orange onto pink) -> blue disappears",
        "push(orange onto last pink) -> blue disappears",
    } <= rules
    release = next(c for c in steps[2] if c.kind == "push")
    assert "push(orange off pink) -> blue reappears" in {r.text for r in induce(release)}
    for step in steps:
        for c in step:
            for r in induce(c):
                assert holds(r, level)


def test_two_buttons_contradict_the_plain_press_rule() -> None:
    level = parse_level(TWO_BUTTONS)
    plain = Rule(kind=RuleKind.PRESS, colour="orange", target="pink", doors="blue")
    last = Rule(kind=RuleKind.PRESS_ALL, colour="orange", target="pink", doors="blue")
    steps = play(level, [F, F])
    first = next(c for c in steps[1] if c.kind == "push")
    assert first.target == "pink" and not first.covers_all and not first.vanished
    assert evidence(plain, first) == -1
    assert evidence(last, first) == 0
    assert not holds(plain, level) and holds(last, level) and holds(plain, "lvl_3")
    assert plain not in induce(first) and last not in induce(first)


DOOR_UNDER_CRATE = """name: door_under_crate
start: 1, 1
grid:
......d.....
..cpD.......
g...........
"""


def test_a_door_under_a_crate_keeps_its_state_and_contradicts_nothing() -> None:
    # the crate covers the button (doors open), then slides off it onto an open door: the other
    # door closes, the covered one stays open (the environment's rule); release still holds
    level = parse_level(DOOR_UNDER_CRATE)
    steps = play(level, [F, F])
    off = next(c for c in steps[1] if c.kind == "push")
    assert off.uncovered == "pink" and off.target is None and off.to == (4, 1)
    assert off.appeared == {(6, 0)} and off.gone_before["blue"] == {(4, 1), (6, 0)}
    release = Rule(kind=RuleKind.RELEASE, colour="orange", target="pink", doors="blue")
    assert evidence(release, off) == 1
    _check_sound(steps[1], level)
