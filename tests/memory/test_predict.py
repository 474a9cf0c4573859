"""World-model quality as prediction: the sanity anchors (a complete true world model predicts
every step, an empty one only the plain steps, a retracted rule loses exactly its steps), wrong
rules mispredict, and ``escagent memory score`` end to end."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.levels.generated import set_members, shipped_sets
from escagent.memory import MemoryStore, RuleKind, gold_rules, parse_rule
from escagent.memory.predict import (
    Predictor,
    random_traces,
    score_steps,
    true_rules,
)
from typer.testing import CliRunner

from escagent.cli import app

LEVELS = ["lvl_3", "lvl_9", "lvl_12", *(set_members(s)[0] for s in shipped_sets())]


@pytest.fixture(scope="module")
def traces() -> dict[str, list]:
    return {level: random_traces(level, traces=2, steps=300, seed=0) for level in LEVELS}


def test_true_rules_predict_every_step(traces: dict[str, list]) -> None:
    for level, steps in traces.items():
        score = score_steps(true_rules(level), steps)
        assert score.interaction_steps > 0, level
        assert score.correct == score.steps and score.unknown == 0, level


def test_empty_memory_predicts_only_the_plain_steps(traces: dict[str, list]) -> None:
    for level, steps in traces.items():
        score = score_steps([], steps)
        plain = sum(s.outcome.plain for s in steps)
        assert score.correct == plain and score.correct_interaction == 0, level
        assert score.unknown == score.interaction_steps, level


def test_a_retracted_rule_loses_exactly_the_steps_it_covered(traces: dict[str, list]) -> None:
    checked = 0
    for level, steps in traces.items():
        # with one button, "push(X onto P) -> B disappears" says what "onto last P" says: keep
        # one of the two, so that no rule is redundant
        rules = [r for r in true_rules(level) if r.kind is not RuleKind.PRESS]
        assert score_steps(rules, steps).correct == len(steps)
        full = Predictor(rules)
        used = [full.predict(s.before, s.action).rules for s in steps]
        for rule in rules:
            covered = {i for i, u in enumerate(used) if rule in u}
            if not covered:
                continue
            fewer = Predictor([r for r in rules if r != rule])
            lost = {
                i
                for i, s in enumerate(steps)
                if fewer.predict(s.before, s.action).outcome != s.outcome
            }
            assert lost == covered, (level, rule.text)
            checked += 1
    assert checked > 20


def test_a_wrong_rule_mispredicts_instead_of_abstaining(traces: dict[str, list]) -> None:
    level = "generated:test-crate_button/000"  # grey walls, which random walks bump into
    steps = traces[level]
    rules = [r for r in true_rules(level) if r.text != "blocks(grey)"]
    wrong = score_steps([*rules, parse_rule("passable(grey)")], steps)
    abstain = score_steps(rules, steps)
    assert wrong.correct == abstain.correct and wrong.unknown < abstain.unknown


def test_curated_gold_sets_leave_some_interactions_unknown(traces: dict[str, list]) -> None:
    """The gold sets name what a level is about, not every push into a wall."""
    scores = [score_steps(gold_rules(level), steps) for level, steps in traces.items()]
    assert any(s.unknown > 0 for s in scores)
    assert all(s.correct_interaction + s.unknown == s.interaction_steps for s in scores)


def test_cli_scores_a_memory_and_references(tmp_path: Path) -> None:
    db = tmp_path / "m.sqlite"
    store = MemoryStore(db)
    rules = [(parse_rule(t), "verified", "test", "") for t in ("blocks(grey)", "pushable(orange)")]
    store.put_rules("mine", rules, "verified", "test")  # type: ignore[arg-type]
    store.close()
    args = ["memory", "score", "--memory-db", str(db), "--level", "generated:test-crate_button"]
    args += ["--reference", "true", "--reference", "empty", "--traces", "1", "--steps", "100"]
    result = CliRunner().invoke(app, [*args, "--format", "json"])
    assert result.exit_code == 0, result.output
    rows = {r["rules"]: r for r in json.loads(result.output)}
    assert set(rows) == {"memory mine", "true", "empty"}
    assert rows["true"]["interaction_accuracy"] == 1.0
    assert rows["empty"]["interaction_accuracy"] == 0.0
    assert 0.0 < rows["memory mine"]["interaction_accuracy"] < 1.0
    assert rows["memory mine"]["steps"] == rows["true"]["steps"]
    bad = CliRunner().invoke(app, ["memory", "score", "--level", "lvl_1"])
    assert bad.exit_code == 2 and "--memory-db" in bad.output
    missing = CliRunner().invoke(app, [*args[:4], "--level", "generated:nope"])
    assert missing.exit_code == 2 and "shipped sets" in missing.output
