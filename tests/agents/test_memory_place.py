"""One memory rule for every agent: without memory_db a private in-memory memory carried across
the agent object's episodes, never the user's global file; "global" only when asked; every run
says where its memory lives."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.memory.store import MemoryStore
from typer.testing import CliRunner

from escagent.agents import make_agent
from escagent.agents.memory_place import GLOBAL, MemoryPlace
from escagent.cli import app


@pytest.fixture
def global_db(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The user's global memory, redirected into tmp_path (never the real data folder)."""
    path = tmp_path / "global" / "memory.db"
    monkeypatch.setenv("ESCAGENT_MEMORY_DB", str(path))
    return path


def test_places_and_their_descriptions(global_db: Path, tmp_path: Path) -> None:
    private = MemoryPlace(None)
    assert private.path is None and "private, in this process only" in private.describe("m")
    assert private.db() is private.db()  # one store for all of the agent's episodes
    assert MemoryPlace(GLOBAL).path == global_db
    assert str(global_db) in MemoryPlace(GLOBAL).describe("m") and "shared global" in (
        MemoryPlace(GLOBAL).describe("m")
    )
    assert MemoryPlace(tmp_path / "f.db").describe("m") == f"memory 'm': {tmp_path / 'f.db'}"
    with pytest.raises(ValueError, match="memory_db must be"):
        MemoryPlace("  ")


@pytest.mark.parametrize("agent", ["explorer", "discovery"])
def test_without_memory_db_nothing_touches_the_global_file(global_db: Path, agent: str) -> None:
    options = {"backend": "random", "llm_calls": 2} if agent == "discovery" else {}
    instance = make_agent(agent, **options)
    record = instance.run("lvl_1", seed=0)
    assert not global_db.exists()
    assert record.memory_result.memory_db == ":memory:"


def test_the_explorer_carries_its_private_memory_across_a_curriculum(global_db: Path) -> None:
    """`curriculum --agent explorer` kept nothing: each level opened a fresh in-memory store."""
    explorer = make_agent("explorer")
    first = explorer.run("lvl_3", seed=0)
    second = explorer.run("lvl_3", seed=0)
    assert first.discoveries
    learned = set(first.memory_result.world_model_rules)
    assert learned <= set(second.memory_result.world_model_rules)
    assert second.steps < first.steps  # it did not test again what it already knew
    assert not global_db.exists()


def test_global_memory_only_by_name(global_db: Path) -> None:
    make_agent("explorer", memory_db=GLOBAL, memory="g").run("lvl_1", seed=0)
    assert global_db.is_file() and "g" in MemoryStore(global_db).memories()


def test_every_cli_run_says_where_its_memory_lives(global_db: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(
        app, ["run", "--agent", "explorer", "--level", "lvl_1", "--no-png", "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    assert "memory 'default': private, in this process only" in result.stderr
    json.loads(result.stdout)  # stdout stays one JSON object
    db = tmp_path / "c.db"
    result = runner.invoke(
        app,
        [
            "curriculum",
            "--agent",
            "explorer",
            "--level",
            "lvl_1",
            "--level",
            "lvl_3",
            "--memory-db",
            str(db),
        ],
    )
    assert result.exit_code == 0, result.output
    assert result.stderr.count(f"memory 'curriculum': {db}") == 2  # once per level
    assert not global_db.exists()
