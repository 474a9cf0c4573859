"""Unwritable output paths (issue 18, item 4): every command checks its outputs before the work
starts, with a clear message and no traceback; a finished result is never lost."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from escagent.memory import Memory
from typer.testing import CliRunner

from escagent.cli import app


def _cannot_write(folder: Path) -> bool:
    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return True
    return False


@pytest.fixture
def read_only(tmp_path: Path) -> Path:
    """A folder nothing can be written into (a chmod-ed one; as root, where permission bits do
    not stop writes, /sys)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    if _cannot_write(folder):
        yield folder
        folder.chmod(0o755)
        return
    folder.chmod(0o755)
    if Path("/sys").is_dir() and _cannot_write(Path("/sys")):
        yield Path("/sys")
        return
    pytest.skip("no read-only folder available")


def _bad_targets(tmp_path: Path, read_only: Path) -> dict[str, tuple[Path, str]]:
    a_file = tmp_path / "a-file"
    a_file.write_text("x", encoding="utf-8")
    a_folder = tmp_path / "a-folder"
    a_folder.mkdir()
    return {
        "read-only": (read_only / "sub" / "out.x", "cannot write in"),
        "folder for a file": (a_folder, "this is a folder"),
        "file in the way": (a_file / "out.x", "is a file, not a folder"),
    }


def _invoke(*args: str) -> object:
    return CliRunner().invoke(app, list(args))


RUN = ["run", "--agent", "random", "--level", "lvl_1", "--max-steps", "5"]


@pytest.mark.parametrize("option", ["--record", "--png", "--cache", "--out"])
def test_run_checks_its_outputs_before_the_episode(
    option: str, tmp_path: Path, read_only: Path
) -> None:
    args = RUN if option != "--cache" else ["run", "--agent", "feedback", "--backend", "scripted"]
    for case, (target, why) in _bad_targets(tmp_path, read_only).items():
        if option == "--out":
            if case == "folder for a file":
                target, why = tmp_path / "a-file", "this is a file; give a folder"
            else:
                target = target.parent if case == "read-only" else target
        extra = [] if option == "--png" else ["--no-png"]
        result = _invoke(*args, option, str(target), *extra)
        assert result.exit_code == 2, (case, result.output)
        assert why in result.output and option in result.output, (case, result.output)
        assert "running" not in result.output and "Traceback" not in result.output


def test_memory_export_import_report_levels_and_sweep_check_paths(
    tmp_path: Path, read_only: Path
) -> None:
    db = tmp_path / "m.sqlite"
    Memory.open(db, "default").store.close()
    rules = tmp_path / "rules.json"
    rules.write_text(json.dumps(["passable(brown)"]), encoding="utf-8")
    config = tmp_path / "c.yaml"
    config.write_text("name: c\nlevels: [lvl_1]\nagents: [random]\n", encoding="utf-8")
    for case, (target, why) in _bad_targets(tmp_path, read_only).items():
        folder = target.parent if case == "read-only" else target
        commands = [
            ["memory", "export", "--memory-db", str(db), "-o", str(target)],
            ["memory", "import", str(rules), "--memory-db", str(target)],
            ["levels", "show", "--level", "lvl_1", "--png", str(target)],
            ["sweep", str(config), "--out", str(target)],
        ]
        if case != "folder for a file":
            commands.append(["report", str(tmp_path), "--out", str(folder)])
        for command in commands:
            result = _invoke(*command)
            assert result.exit_code == 2, (case, command, result.output)
            assert why in result.output and "Traceback" not in result.output, (case, command)


def test_the_default_runs_folder_is_checked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").write_text("not a folder", encoding="utf-8")
    config = tmp_path / "c.yaml"
    config.write_text("name: c\nlevels: [lvl_1]\nagents: [random]\n", encoding="utf-8")
    result = _invoke("sweep", str(config))
    assert result.exit_code == 2 and "runs is a file, not a folder" in result.output


def test_outputs_in_folders_that_do_not_exist_yet_pass_the_check(tmp_path: Path) -> None:
    target = tmp_path / "later" / "record.json"
    result = _invoke(*RUN, "--record", str(target), "--no-png", "--format", "json")
    assert result.exit_code == 0 and target.is_file()
    json.loads(target.read_text(encoding="utf-8"))
