"""Commands that read or import a memory use the shared global memory file only when asked for
(``--memory-db global`` or ``$ESCAGENT_MEMORY_DB``); otherwise they say how to choose one and
touch nothing (issue 17: a lvl_5 prompt held a rule learned in an unrelated lvl_3 run)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.memory import Memory
from escagent.memory.sources import memory_world_model
from escagent.memory.store import MemoryLocationError, chosen_db_path
from typer.testing import CliRunner

from escagent.cli import app

runner = CliRunner()


@pytest.fixture
def data_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The user's data folder, redirected into tmp_path, with no $ESCAGENT_MEMORY_DB."""
    home = tmp_path / "data"
    monkeypatch.setenv("XDG_DATA_HOME", str(home))
    monkeypatch.delenv("ESCAGENT_MEMORY_DB", raising=False)
    return home


@pytest.fixture
def rules(tmp_path: Path) -> Path:
    path = tmp_path / "rules.json"
    path.write_text(json.dumps(["passable(brown)"]), encoding="utf-8")
    return path


def _memory(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, ["memory", *args])
    return result.exit_code, result.output


def test_without_a_database_the_commands_say_how_to_choose_and_touch_nothing(
    data_home: Path, rules: Path
) -> None:
    for args in (["show"], ["list"], ["import", str(rules)]):
        code, out = _memory(*args)
        assert code == 2, out
        assert "which memory database?" in out and "--memory-db FILE" in out
        assert "--memory-db global" in out and "ESCAGENT_MEMORY_DB" in out
        assert str(data_home / "escagent" / "memory.db") in out  # where the shared one is
    assert not data_home.exists()
    with pytest.raises(MemoryLocationError):
        chosen_db_path(None)


def test_global_by_name_or_by_the_environment_variable(
    data_home: Path, rules: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shared = data_home / "escagent" / "memory.db"
    code, out = _memory("import", str(rules), "--memory-db", "global", "-m", "g")
    assert code == 0, out
    assert shared.is_file() and "the shared global memory" in out
    code, out = _memory("show", "--memory-db", "global", "-m", "g", "--format", "json")
    assert code == 0 and "brown cells" in out
    chosen = tmp_path / "chosen.db"
    monkeypatch.setenv("ESCAGENT_MEMORY_DB", str(chosen))
    code, out = _memory("import", str(rules), "-m", "e")
    assert code == 0, out
    assert chosen.is_file() and f"memory database: {chosen} (from $ESCAGENT_MEMORY_DB)" in out
    assert Memory.open(shared, "g").store.memories() == ["g"]  # the other file is untouched


def test_nlwm_memory_without_a_file_names_the_ways_to_give_one(
    data_home: Path, rules: Path
) -> None:
    with pytest.raises(ValueError, match=r"memory:FILE::demo.*memory:global::demo"):
        memory_world_model("memory:demo")
    assert not data_home.exists()
    assert _memory("import", str(rules), "--memory-db", "global", "-m", "demo")[0] == 0
    assert [r.sentence for r in memory_world_model("memory:global::demo")]


def test_a_run_on_a_memory_world_model_says_where_it_reads_it(data_home: Path, rules: Path) -> None:
    from escagent.agents import make_agent

    reply = json.dumps({"plan": "go right", "actionSeq": [0] * 14})
    run = ["run", "--agent", "single-shot", "--level", "lvl_1", "--no-png", "--backend"]
    run += ["scripted", "--backend-opt", f"replies={json.dumps([reply])}", "--nlwm"]
    result = runner.invoke(app, [*run, "memory:demo"])
    assert result.exit_code == 2 and "memory:FILE::demo" in result.output
    assert not data_home.exists()
    assert _memory("import", str(rules), "--memory-db", "global", "-m", "demo")[0] == 0
    result = runner.invoke(app, [*run, "memory:global::demo"])
    shared = data_home / "escagent" / "memory.db"
    assert result.exit_code == 0, result.output
    assert f"world model: memory 'demo' of {shared} (read only)" in result.output
    for agent in ("single-shot", "feedback"):
        assert make_agent(agent, nlwm="gold").memory_location is None
        located = make_agent(agent, nlwm=f"memory:{shared}::demo@1").memory_location
        assert located == f"world model: memory 'demo' version 1 of {shared} (read only)"
