"""The closed-loop agents on the real embedded model (Gemma 3 270M through llama.cpp).

These episodes prove the pipeline runs on a real model: prompts render, grammar-constrained replies
parse into the planner's schema, skills compile, the memory verifies what the environment showed.
What the 270M base model decides says nothing about an LLM's competence.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from escagent.agents import make_agent
from escagent.cli import app

REAL = {"backend_options": {"n_threads": 1}, "chunk": 4, "max_tokens": 96, "retries": 0}


@pytest.mark.slow
def test_feedback_episode_on_the_embedded_model() -> None:
    record = make_agent("feedback", llm_calls=2, **REAL).run("lvl_1", seed=0)
    assert 1 <= record.llm_calls <= 2 and len(record.turns) == record.llm_calls
    assert record.config["backend"] == "llamacpp" and "gemma" in str(record.config["model"])
    for turn in record.turns:
        assert turn.call is not None and turn.call.input_tokens > 0
        # a reply either parsed into the schema or failed with a recorded reason
        assert (turn.call.parsed is not None) != (turn.call.error_kind is not None)
    assert set(record.actions) <= {0, 1, 2} and record.steps == len(record.actions)


@pytest.mark.slow
def test_discovery_episode_on_the_embedded_model_then_memory_show(tmp_path: Path) -> None:
    db = tmp_path / "memory.db"
    record = make_agent("discovery", memory_db=str(db), memory="real", llm_calls=2, **REAL).run(
        "lvl_1", seed=0
    )
    assert record.llm_calls >= 1
    assert 0.0 <= record.memory_result.world_model_recall <= 1.0
    result = CliRunner().invoke(
        app, ["memory", "show", "--memory-db", str(db), "--memory", "real"], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    for rule in record.discoveries:
        assert rule in result.output
