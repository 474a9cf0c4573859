"""The LLM-free explorer: it solves levels from an empty memory, and pointed at one memory along
the curriculum it discovers every gold rule of each level (precision and recall 1.0) and solves
it. This is the check that the rule vocabulary and the verifier are complete."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.env import make
from escagent.memory import Memory, gold_rules

from escagent.agents.base import AGENTS, make_agent
from escagent.agents.explorer import ExplorerAgent
from escagent.types import EpisodeRecord

CURRICULUM = ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")


def _replay_completes(record: EpisodeRecord) -> bool:
    """The recorded actions reach the goal in a fresh environment (the record is honest)."""
    env = make(record.level)
    env.reset(seed=record.seed)
    terminated = False
    for a in record.actions:
        _, _, terminated, _, _ = env.step(a)
        if terminated:
            break
    return bool(terminated)


def test_registered() -> None:
    assert AGENTS["explorer"] == "escagent.agents.explorer:ExplorerAgent"
    assert isinstance(make_agent("explorer", max_steps=50), ExplorerAgent)


@pytest.mark.parametrize("level", ["lvl_1", "lvl_3", "lvl_5", "lvl_9"])
def test_solves_without_any_llm_from_an_empty_memory(level: str) -> None:
    record = ExplorerAgent().run(level, seed=0)
    assert record.completed, record.error
    assert record.llm_calls == 0 and record.error is None
    assert _replay_completes(record)
    assert record.memory_result.world_model_precision == 1.0
    assert record.memory_result.world_model_recall == 1.0
    assert set(record.discoveries) >= {r.text for r in gold_rules(level)}
    assert record.steps < 200


@pytest.mark.parametrize("level", ["lvl_11", "lvl_12"])
def test_solves_the_multi_push_levels_from_an_empty_memory(level: str) -> None:
    record = ExplorerAgent().run(level, seed=0)
    assert record.completed, (record.error, record.plan)
    assert _replay_completes(record) and record.memory_result.world_model_precision == 1.0
    if level == "lvl_12":
        # the key crate's push into the cyan door is out of reach until purple crates are known
        # to move; the order asks again once neither a test nor the goal is left
        tests = record.tests or []
        assert tests.index("push purple cyan floor") > tests.index("push purple floor floor")
        # one key: absorbed into a crate, it cannot also open the door (one episode shows one)
        assert set(record.memory_result.gold_missing) == {
            "push(orange into yellow) -> orange becomes purple, yellow disappears",
            "blocks(cyan)",
            "opens(carrying yellow, cyan)",
        }


def test_curriculum_discovers_every_gold_rule_then_solves(tmp_path: Path) -> None:
    db = tmp_path / "curriculum.db"
    for i, level in enumerate(CURRICULUM):
        record = ExplorerAgent(memory_db=db, memory="curriculum", episode=i).run(level, seed=0)
        assert record.completed, (level, record.error, record.plan)
        assert _replay_completes(record)
        result = record.memory_result
        assert result.world_model_recall == 1.0, (level, result.gold_missing)
        assert result.world_model_precision == 1.0, level
        mem = Memory.open(db, "curriculum")
        score = mem.score(level)
        assert score.recall == 1.0 and score.precision == 1.0 and score.wrong == []
        for hit in score.verified_at:  # provenance: every gold rule was verified on some level
            assert hit.level in CURRICULUM[: i + 1] and hit.step is not None
    versions = Memory.open(db, "curriculum").history()
    assert versions and all(v.change == "added" for v in versions)


def test_a_second_episode_starts_from_the_memory(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    first = ExplorerAgent(memory_db=db, memory="m").run("lvl_3", seed=0)
    second = ExplorerAgent(memory_db=db, memory="m", episode=1).run("lvl_3", seed=0)
    assert first.completed and second.completed
    assert len(second.tests) < len(first.tests)
    gold = {r.text for r in gold_rules("lvl_3")}
    assert gold <= set(first.discoveries)
    assert not gold & set(second.discoveries)  # nothing of the gold is learned twice
    assert second.memory_result.world_model_recall == 1.0
    assert "blue cells disappear" in second.memory_result.world_model


def test_start_from_a_version(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    ExplorerAgent(memory_db=db, memory="base").run("lvl_1", seed=0)
    record = ExplorerAgent(memory_db=db, memory="copy", start_from="base@1").run("lvl_1", seed=0)
    assert record.completed
    assert record.tests == []  # version 1 holds passable(brown): only the goal is new
    assert record.discoveries == ["goal(green)"]
    with pytest.raises(ValueError, match="is not in"):
        ExplorerAgent(memory_db=db, memory="other", start_from="nope").run("lvl_1")


def test_step_budget_is_respected() -> None:
    record = ExplorerAgent(max_steps=10).run("lvl_3", seed=0)
    assert not record.completed and record.steps == 10
    assert record.error == "step budget used up"
