"""The curated gold rules predict every interaction step but the documented omissions, on every
built-in level and every shipped test level; the complete true world model predicts all of them."""

from __future__ import annotations

import pytest
from escagent.levels import builtin_names
from escagent.levels.generated import set_members, shipped_sets
from escagent.memory import gold_rules, parse_rule
from escagent.memory.gold_gaps import (
    BLOCKED_PUSH,
    CARRYING_INTO_WALL,
    OMISSIONS,
    UNEXPLAINED,
    gold_shortfall,
    omission,
)
from escagent.memory.predict import random_traces, score_steps, true_rules

GROUPS = {"builtin": list(builtin_names())} | {s: set_members(s) for s in shipped_sets()}


@pytest.mark.parametrize("group", sorted(GROUPS))
def test_gold_plus_its_documented_omissions_predicts_every_interaction(group: str) -> None:
    for level in GROUPS[group]:
        steps = random_traces(level, traces=1, steps=200, seed=0)
        complete = score_steps(true_rules(level), steps)
        assert complete.correct == complete.steps, level  # the anchor, for the complete model
        counts = gold_shortfall(level, steps)
        assert counts[UNEXPLAINED] == 0, (level, counts)  # gold is never wrong, gaps are known
        assert set(counts) <= {"predicted", *OMISSIONS}
        # the gold set with exactly the omitted kinds of rule added predicts every step
        gold = gold_rules(level)
        added = [r for r in true_rules(level) if r not in gold and omission(r) != UNEXPLAINED]
        full = score_steps([*gold, *added], steps)
        assert full.correct_interaction == full.interaction_steps, level


def test_the_shortfall_is_counted_by_kind() -> None:
    steps = random_traces("lvl_10", traces=2, steps=300, seed=0)  # two crates, walls
    counts = gold_shortfall("lvl_10", steps)
    assert counts[BLOCKED_PUSH] > 0 and counts["predicted"] > 0
    assert sum(counts.values()) == score_steps([], steps).interaction_steps
    key_walls = "generated:test-key_keydoor/002"  # a random walk carries the key into walls
    counts = gold_shortfall(key_walls, random_traces(key_walls, traces=2, steps=300, seed=0))
    assert counts[CARRYING_INTO_WALL] > 0


def test_omission_kinds() -> None:
    assert omission(parse_rule("push(orange into grey) -> blocked")) == BLOCKED_PUSH
    assert omission(parse_rule("blocks(carrying yellow, grey)")) == CARRYING_INTO_WALL
    assert omission(parse_rule("push(orange onto brown)")) == "slide onto brown or green"
    assert omission(parse_rule("push(purple onto green)")) == "slide onto brown or green"
    assert omission(parse_rule("blocks(grey)")) == UNEXPLAINED
