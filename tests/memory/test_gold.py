"""Gold rule sets: they hold, they cover the thesis' gold NLWM statements, and scoring works."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.levels import builtin_names
from escagent.levels.generated import set_members, shipped_sets
from escagent.memory import gold_rules, gold_text, holds, level_colours, parse_rule, score

#: The rules each thesis gold NLWM statement asserts, by colour (the lvl_12 statements say more).
THESIS_CLAIMS: dict[str, set[str]] = {
    "green": {"goal(green)"},
    "brown": {"passable(brown)"},
    "orange": {"pushable(orange)"},
    "pink": {"push(orange onto pink) -> blue disappears"},
    "blue": {"push(orange onto pink) -> blue disappears", "blocks(blue)"},
    "yellow": {"pickup(yellow)"},
    "cyan": {"opens(carrying yellow, cyan)", "blocks(cyan)"},
    "grey": {"blocks(grey)"},
    "purple": {
        "pushable(purple)",
        "push(purple into orange) -> orange becomes purple",
        "push(purple into cyan) -> purple becomes orange, cyan disappears",
    },
}
LVL_12_MORE: dict[str, set[str]] = {
    "orange": {"push(orange into yellow) -> orange becomes purple, yellow disappears"},
    "yellow": {
        "push(orange into orange, carrying yellow) -> orange becomes purple, agent loses yellow"
    },
}


@pytest.mark.parametrize("name", builtin_names())
def test_every_gold_rule_holds_and_is_about_the_level(name: str) -> None:
    rules = gold_rules(name)
    assert rules, name
    colours = level_colours(name)
    for rule in rules:
        assert holds(rule, name), (name, rule.text)
        assert rule.colours() <= colours, (name, rule.text)
    assert gold_text(name).count("\n") == len(rules) - 1


def test_every_gold_rule_holds_on_every_shipped_test_level() -> None:
    """Generated levels have two buttons where the thesis' have one: the door rule is then the
    one about the last button (covering one of two opens nothing)."""
    two_buttons = 0
    for name in shipped_sets():
        for ref in set_members(name):
            rules = gold_rules(ref)
            for rule in rules:
                assert holds(rule, ref), (ref, rule.text)
            if "push(orange onto last pink) -> blue disappears" in {r.text for r in rules}:
                two_buttons += 1
    assert two_buttons > 5


def test_gold_sets_cover_the_thesis_nlwm(reference: Path) -> None:
    gold = json.loads((reference / "nlwm_gold.json").read_text(encoding="utf-8"))["levels"]
    for level, statements in gold.items():
        ours = {r.text for r in gold_rules(level)}
        for colour in statements:
            claimed = set(THESIS_CLAIMS[colour])
            if level == "lvl_12":
                claimed |= LVL_12_MORE.get(colour, set())
            assert claimed <= ours, (level, colour, claimed - ours)
        # colours our gold speaks about but the thesis' NLWM does not describe
        extra = {parse_rule(t).colour for t in ours} - set(statements)
        assert extra <= {"pink", "grey"}, (level, extra)
    # the one notable difference: lvl_12 has grey walls its thesis NLWM does not mention
    assert "grey" not in gold["lvl_12"] and "blocks(grey)" in {r.text for r in gold_rules("lvl_12")}


def test_lvl_11_needs_crates_to_cross_brown() -> None:
    assert "push(orange onto brown)" in {r.text for r in gold_rules("lvl_11")}
    assert "push(orange onto brown)" not in {r.text for r in gold_rules("lvl_3")}


def test_score() -> None:
    found = ["passable(brown)", "blocks(grey)", "push(orange into grey) -> blocked"]
    s = score(found, "lvl_1")
    assert s.recall == 0.5 and s.missing == ["goal(green)"]
    assert s.precision == 1.0
    assert s.off_level == ["blocks(grey)", "push(orange into grey) -> blocked"]
    s = score([*found, "passable(grey)", "goal(green)"], "lvl_11")
    assert s.recall == 3 / len(s.gold)
    assert s.wrong == ["passable(grey)"]
    assert s.extra == ["push(orange into grey) -> blocked"]
    assert s.precision == pytest.approx(4 / 5)
    assert score([], "lvl_1").precision is None
