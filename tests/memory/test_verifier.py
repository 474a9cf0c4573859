"""The verifier: events alone confirm rules, planners cannot, contradictions retract."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.levels import load_level, parse_level
from escagent.memory import Memory, Policy, RuleSyntaxError, parse_rule

from .memory_helpers import INTO_BROWN, ONTO_BUTTON, TWO_BUTTONS, corridor, run_memory

F = 2


@pytest.fixture
def mem(tmp_path: Path) -> Memory:
    return Memory.open(tmp_path / "m.db", "test", run_id="run1")


def test_confirms_passable_brown_on_lvl_1_from_events_alone(mem: Memory) -> None:
    assert mem.world_model_text() == ""
    run_memory(mem, load_level("lvl_1"), INTO_BROWN, episode=3)
    assert mem.status("passable(brown)") == "verified"
    [d] = mem.discoveries()
    where = (d.rule, d.run_id, d.level, d.episode, d.step)
    assert where == ("passable(brown)", "run1", "lvl_1", 3, 4)
    assert d.confirmations == 1 and d.contradictions == 0
    assert mem.world_model_text() == parse_rule("passable(brown)").sentence
    # again: one more confirmation, still one discovery and one version
    run_memory(mem, load_level("lvl_1"), [*INTO_BROWN, F, F], episode=4)
    record = mem.store.rule("test", parse_rule("passable(brown)"))
    assert record is not None and record.confirmations == 2
    assert [v.change for v in mem.history()] == ["added"]
    ev = mem.store.evidence("test", parse_rule("passable(brown)"))
    assert ev[0].detail.startswith("walked into brown at (3,8)") and ev[0].step == 4


def test_refuses_a_false_hypothesis_the_planner_insists_on(mem: Memory) -> None:
    for _ in range(5):
        rec = mem.propose("blocks(brown)", source="planner", test="walk into the ring")
        assert rec.status == "hypothesis" and rec.confirmations == 0
    assert rec.proposals == 5 and rec.test == "walk into the ring"
    assert [r.rule for r in mem.untested_hypotheses()] == ["blocks(brown)"]
    assert mem.world_model_text() == ""
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    assert mem.status("blocks(brown)") == "refuted"
    assert mem.status("passable(brown)") == "verified"
    for _ in range(3):
        assert mem.propose("blocks(brown)").status == "refuted"
    assert "stop" not in mem.world_model_text()
    assert mem.untested_hypotheses() == []


def test_planner_text_outside_the_vocabulary_is_a_clear_error(mem: Memory) -> None:
    with pytest.raises(RuleSyntaxError, match="Rules look like"):
        mem.propose("brown is a false wall")


def test_retracts_a_rule_a_crafted_level_contradicts(mem: Memory) -> None:
    plain = "push(orange onto pink) -> blue disappears"
    run_memory(mem, load_level("lvl_3"), ONTO_BUTTON)
    assert mem.status(plain) == "verified"
    assert mem.status("push(orange onto last pink) -> blue disappears") == "verified"
    assert plain in [r.text for r in mem.world_model_rules()]
    # two buttons: covering one of them opens nothing
    run_memory(mem, parse_level(TWO_BUTTONS), [F, F], episode=1)
    assert mem.status(plain) == "retracted"
    assert mem.status("push(orange onto last pink) -> blue disappears") == "verified"
    assert plain not in [r.text for r in mem.world_model_rules()]
    versions = mem.history()
    assert versions[-1].change == "retracted" and versions[-1].rules_changed == [plain]
    assert "two_buttons" in versions[-1].cause and "contradicted" in versions[-1].cause
    d = next(d for d in mem.discoveries() if d.rule == plain)
    assert d.status == "retracted" and "two_buttons" in (d.retracted_where or "")
    # the version before the retraction still has it
    assert parse_rule(plain).sentence in mem.world_model_text(version=versions[-2].version)


def test_thresholds_are_configurable(tmp_path: Path) -> None:
    mem = Memory.open(tmp_path / "m.db", "t", policy=Policy(confirm_after=2))
    run_memory(mem, load_level("lvl_1"), INTO_BROWN[:4])  # one step into brown
    assert mem.status("passable(brown)") == "hypothesis"
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)  # two steps on brown
    assert mem.status("passable(brown)") == "verified"
    keep = Memory.open(tmp_path / "m.db", "keep", policy=Policy(retract=False))
    run_memory(keep, load_level("lvl_3"), ONTO_BUTTON)
    run_memory(keep, parse_level(TWO_BUTTONS), [F, F])
    rec = keep.store.rule("keep", parse_rule("push(orange onto pink) -> blue disappears"))
    assert rec is not None and rec.status == "verified" and rec.contradictions == 1


def test_given_rules_wait_for_the_environment(mem: Memory) -> None:
    mem.import_data(["passable(brown)", "passable(grey)"])
    assert mem.status("passable(brown)") == "given"
    assert "brown" in mem.world_model_text() and "grey" in mem.world_model_text()
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    assert mem.status("passable(brown)") == "verified"
    # walk into a grey wall: the given passable(grey) is refuted
    run_memory(mem, corridor("w"), [F])
    assert mem.status("passable(grey)") == "refuted"
    assert mem.status("blocks(grey)") == "verified"
    assert "grey cells and through" not in mem.world_model_text()


def test_unknown_colours_and_untested(mem: Memory) -> None:
    colours = load_level("lvl_3").colours()
    assert mem.unknown_colours(colours) == ["green", "orange", "pink", "blue", "brown"]
    run_memory(mem, load_level("lvl_3"), ONTO_BUTTON)
    assert mem.unknown_colours(colours) == ["green", "brown"]
    mem.propose("blocks(blue)", test="walk into the blue cell")
    assert [r.rule for r in mem.untested_hypotheses()] == ["blocks(blue)"]
