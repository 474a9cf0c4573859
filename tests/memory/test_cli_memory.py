"""``escagent memory ...`` end to end through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.levels import load_level
from escagent.memory import Memory
from typer.testing import CliRunner

from escagent.cli import app

from .memory_helpers import INTO_BROWN, ONTO_BUTTON, run_memory

runner = CliRunner()


@pytest.fixture
def db(tmp_path: Path) -> Path:
    path = tmp_path / "m.db"
    mem = Memory.open(path, "demo", run_id="r1")
    run_memory(mem, load_level("lvl_3"), ONTO_BUTTON)
    run_memory(mem, load_level("lvl_1"), INTO_BROWN, episode=1)
    mem.propose("blocks(blue)", test="walk into blue")
    return path


def _run(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, ["memory", *args])
    return result.exit_code, result.output


def test_show_formats(db: Path) -> None:
    code, out = _run("show", "--memory-db", str(db), "-m", "demo", "--format", "json")
    assert code == 0, out
    data = json.loads(out)
    rules = {r["rule"]: r for r in data["rules"]}
    assert "passable(brown)" in rules and "blocks(blue)" not in rules
    assert rules["passable(brown)"]["verified_where"].startswith("step 4 of episode 1 of lvl_1")
    assert "brown cells" in data["world_model"]
    code, out = _run("show", "--memory-db", str(db), "-m", "demo", "--format", "md", "--all")
    assert code == 0 and "| hypothesis | blocks(blue) |" in out and "World model (NLWM):" in out
    code, out = _run("show", "--memory-db", str(db), "-m", "demo")
    assert code == 0 and "pushable(orange)" in out


def test_history_and_diff(db: Path) -> None:
    code, out = _run("history", "--memory-db", str(db), "-m", "demo", "-f", "json")
    assert code == 0
    versions = json.loads(out)
    assert versions[0]["change"] == "added" and versions[-1]["rules_changed"] == ["passable(brown)"]
    code, out = _run("diff", "--gold", "lvl_3", "--memory-db", str(db), "-m", "demo", "-f", "json")
    assert code == 0
    score = json.loads(out)
    assert score["precision"] == 1.0 and score["recall"] == 4 / 8
    assert "goal(green)" in score["missing"]
    code, out = _run("diff", "--gold", "lvl_3", "--memory-db", str(db), "-m", "demo", "-f", "md")
    assert code == 0 and "| MISSING | goal(green) |" in out and "recall 0.50" in out


def test_export_import_forget(db: Path, tmp_path: Path) -> None:
    out_file = tmp_path / "demo.json"
    code, _ = _run("export", "--memory-db", str(db), "-m", "demo", "-o", str(out_file))
    assert code == 0
    other = tmp_path / "other.db"
    code, out = _run("import", str(out_file), "--memory-db", str(other), "-m", "copy")
    assert code == 0 and "imported 6 rule(s)" in out
    code, out = _run("show", "--memory-db", str(other), "-m", "copy", "-f", "json", "--all")
    statuses = {r["rule"]: r["status"] for r in json.loads(out)["rules"]}
    assert statuses["passable(brown)"] == "given" and statuses["blocks(blue)"] == "hypothesis"
    code, out = _run("forget", "passable(brown)", "--memory-db", str(other), "-m", "copy")
    assert code == 0 and "forgot passable(brown)" in out
    code, out = _run("forget", "passable(brown)", "--memory-db", str(other), "-m", "copy")
    assert code == 1 and "does not hold" in out
    code, out = _run("history", "--memory-db", str(other), "-m", "copy", "-f", "json")
    assert [v["change"] for v in json.loads(out)] == ["imported", "forgotten"]


def test_user_errors_are_clear(db: Path, tmp_path: Path) -> None:
    code, out = _run("show", "--memory-db", str(tmp_path / "missing.db"))
    assert code == 2 and "no memory database" in out
    code, out = _run("show", "--memory-db", str(db), "-m", "nope")
    assert code == 2 and "memories there: demo" in out
    code, out = _run("show", "--memory-db", str(db), "-m", "demo", "-f", "xml")
    assert code == 2 and "--format must be one of" in out
    code, out = _run("forget", "brown is passable", "--memory-db", str(db), "-m", "demo")
    assert code == 2 and "Rules look like" in out
    code, out = _run("diff", "--gold", "lvl_99", "--memory-db", str(db), "-m", "demo")
    assert code == 2 and "neither a built-in level" in out
    broken = tmp_path / "broken.json"
    broken.write_text('{"rules": [', encoding="utf-8")
    code, out = _run("import", str(broken), "--memory-db", str(db))
    assert code == 2 and "not valid JSON" in out
    junk = tmp_path / "junk.db"
    junk.write_text("not sqlite " * 200)
    code, out = _run("show", "--memory-db", str(junk))
    assert code == 2 and "not a usable memory database" in out
