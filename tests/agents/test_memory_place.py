"""One memory rule for every agent and command: without memory_db, $ESCAGENT_MEMORY_DB when set
(the user asking, as for the memory commands), else a private in-memory memory carried across the
agent object's episodes, never the user's global file; "global" only when asked; every run says
where its memory lives."""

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
    """The user's global memory in the user data folder, redirected into tmp_path (never the real
    data folder), with no $ESCAGENT_MEMORY_DB."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.delenv("ESCAGENT_MEMORY_DB", raising=False)
    return tmp_path / "data" / "escagent" / "memory.db"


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


@pytest.mark.parametrize("agent", ["explorer", "discovery"])
def test_the_environment_variable_is_asking_for_that_file(
    global_db: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, agent: str
) -> None:
    """Setting $ESCAGENT_MEMORY_DB switches every agent off its private memory, as it does for
    the memory commands; ``:memory:`` still asks for a private one."""
    chosen = tmp_path / "chosen.db"
    monkeypatch.setenv("ESCAGENT_MEMORY_DB", str(chosen))
    options = {"backend": "random", "llm_calls": 2} if agent == "discovery" else {}
    instance = make_agent(agent, memory="m", **options)
    assert instance.place.path == chosen
    assert instance.place.describe("m") == (
        f"memory 'm': {chosen} (from $ESCAGENT_MEMORY_DB; --memory-db :memory: for a private one)"
    )
    record = instance.run("lvl_1", seed=0)
    assert record.memory_result.memory_db == str(chosen)
    assert chosen.is_file() and "m" in MemoryStore(chosen).memories()
    private = make_agent(agent, memory_db=":memory:", **options)
    assert private.place.path is None
    assert private.run("lvl_1", seed=0).memory_result.memory_db == ":memory:"
    assert not global_db.exists()


def test_the_commands_follow_the_environment_variable_and_say_so(
    global_db: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    chosen = tmp_path / "chosen.db"
    monkeypatch.setenv("ESCAGENT_MEMORY_DB", str(chosen))
    runner = CliRunner()
    args = ["--agent", "explorer", "--level", "lvl_3"]
    result = runner.invoke(app, ["curriculum", *args])
    assert result.exit_code == 0, result.output
    assert result.stderr.count(f"memory 'curriculum': {chosen} (from $ESCAGENT_MEMORY_DB") == 1
    learned = MemoryStore(chosen).memories()
    assert learned == ["curriculum"]
    shown = runner.invoke(app, ["memory", "show", "-m", "curriculum", "--format", "json"])
    assert shown.exit_code == 0, shown.output  # the memory commands read the same file
    result = runner.invoke(app, ["run", *args, "--no-png", "--memory-db", ":memory:"])
    assert result.exit_code == 0, result.output
    assert "memory 'default': private, in this process only" in result.stderr
    assert MemoryStore(chosen).memories() == ["curriculum"]
    assert not global_db.exists()
