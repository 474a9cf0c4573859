"""Data integrity (issue 18, items 1, 2 and 5): a rerun episode starts from exactly the memory it
would have had, two sweeps never run on one store at once, read-only memory commands write
nothing and refuse what is not a memory."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from escagent.memory import Memory, MemoryStore, MemoryStoreError, parse_rule
from typer.testing import CliRunner

from escagent.cli import app
from escagent.experiments import ConfigError, EpisodeStore, parse_config, run_sweep
from escagent.experiments.lock import SweepLocked

REPO = Path(__file__).resolve().parents[2]
ESCAGENT = str(Path(sys.executable).with_name("escagent"))

LEVELS = ["lvl_1", "lvl_3"]
SEEDS = [2, 3]


def _explorer_grid(name: str, agent: dict[str, Any]) -> Any:
    return parse_config(
        {
            "name": name,
            "levels": LEVELS,
            "seeds": SEEDS,
            "agents": [agent],
        },
        allow_import=True,
    )


def _episodes(db: Path) -> dict[tuple[str, int], dict[str, Any]]:
    store = EpisodeStore(db, create=False)
    out = {}
    for row in store.episodes():
        record = json.loads(row["record"])
        out[(row["level"], row["seed"])] = {
            "steps": record["steps"],
            "actions": record["actions"],
            "discoveries": record["extra"]["discoveries"],
            "completed": record["completed"],
        }
    store.close()
    return out


def test_a_killed_episode_reruns_from_the_memory_it_started_with(tmp_path: Path) -> None:
    memory = {"memory_db": "{run_dir}/memory/{key}.sqlite", "max_steps": 300}
    clean_db = tmp_path / "clean" / "episodes.sqlite"
    clean = _explorer_grid("clean", {"name": "explorer", "options": memory})
    assert run_sweep(clean, clean_db, workers=1).finished == len(LEVELS) * len(SEEDS)

    marker = tmp_path / "killed.marker"
    killed_agent = {
        "name": "tests.reliability.agents:KilledOnceExplorer",
        "label": "explorer",
        "options": {**memory, "marker": str(marker)},
    }
    killed = _explorer_grid("killed", killed_agent)
    db = tmp_path / "killed" / "episodes.sqlite"
    first = run_sweep(killed, db, workers=1)
    assert marker.read_text(encoding="utf-8") != "killed holding 0 rules"  # it had written
    assert first.failed == 1 and first.failures[0][1] == "worker_died"
    again = run_sweep(killed, db, workers=1)
    assert again.finished == 1 and again.failed == 0
    assert _episodes(db) == _episodes(clean_db)  # episode by episode


def _wait_for(path: Path, proc: subprocess.Popen[bytes], timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


def _start_sweep(config: Path, db: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [ESCAGENT, "sweep", str(config), "--out", str(db), "--allow-import"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def test_a_second_sweep_on_one_store_is_refused_until_the_first_is_gone(tmp_path: Path) -> None:
    started, release = tmp_path / "started", tmp_path / "release"
    data = {
        "name": "locked",
        "levels": ["lvl_1"],
        "seeds": [0, 1],
        "agents": [
            {
                "name": "tests.reliability.agents:WaitingAgent",
                "options": {"started": str(started), "release": str(release)},
            }
        ],
    }
    config = tmp_path / "locked.yaml"
    config.write_text(yaml.safe_dump(data), encoding="utf-8")
    db = tmp_path / "runs" / "episodes.sqlite"
    parsed = parse_config(data, allow_import=True)

    first = _start_sweep(config, db)
    _wait_for(started, first)
    with pytest.raises(SweepLocked, match=r"another sweep is running on .*\(pid \d+"):
        run_sweep(parsed, db)
    second = CliRunner().invoke(app, ["sweep", str(config), "--out", str(db), "--allow-import"])
    assert second.exit_code == 2 and "another sweep is running" in second.output
    os.kill(first.pid, signal.SIGKILL)  # the owner dies without cleaning up
    first.wait(timeout=60)
    release.touch()
    result = run_sweep(parsed, db)  # the lock did not stay stuck
    assert result.finished == 2 and result.failed == 0
    again = _start_sweep(config, db)
    _out, err = again.communicate(timeout=120)
    assert again.returncode == 0 and b"all 2/2 episodes are done" in err


def test_import_paths_in_a_config_need_allow_import(tmp_path: Path) -> None:
    data = {"name": "x", "levels": ["lvl_1"], "agents": [{"name": "os:system"}]}
    with pytest.raises(ConfigError, match=r"import path.*--allow-import"):
        parse_config(data)
    config = tmp_path / "evil.yaml"
    config.write_text(yaml.safe_dump(data), encoding="utf-8")
    result = CliRunner().invoke(app, ["sweep", str(config), "--dry-run"])
    assert result.exit_code == 2 and "--allow-import" in result.output
    evil = {"name": "x", "levels": ["lvl_1"], "agents": [{"name": "feedback"}]}
    evil["axes"] = {"models": [{"backend": "os:system"}]}
    with pytest.raises(ConfigError, match="unknown backend 'os:system'"):
        parse_config(evil, allow_import=True)


# ----------------------------------------------------------------------------- read-only memory


def _memory_cli(*args: str) -> Any:
    return CliRunner().invoke(app, ["memory", *args])


def _tables(path: Path) -> list[str]:
    with sqlite3.connect(path) as conn:
        return sorted(r[0] for r in conn.execute("select name from sqlite_master"))


def test_read_commands_never_write_into_a_foreign_database(tmp_path: Path) -> None:
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as conn:
        conn.execute("create table episodes (key text)")
    empty = tmp_path / "empty.sqlite"
    empty.touch()
    for path, why in ((other, "not an escagent memory database"), (empty, "empty database")):
        before = path.read_bytes()
        for command in ("show", "list", "history", "export"):
            result = _memory_cli(command, "--memory-db", str(path))
            assert result.exit_code == 2, (command, result.output)
            assert why in result.output and "Traceback" not in result.output
        result = _memory_cli("diff", "--gold", "lvl_1", "--memory-db", str(path))
        assert result.exit_code == 2 and why in result.output
        assert path.read_bytes() == before
    assert _tables(other) == ["episodes"]
    # writing commands refuse another application's database too
    rules = tmp_path / "rules.json"
    rules.write_text('["passable(brown)"]', encoding="utf-8")
    result = _memory_cli("import", str(rules), "--memory-db", str(other))
    assert result.exit_code == 2 and "not an escagent memory database" in result.output
    assert _tables(other) == ["episodes"]


def test_wrong_schema_versions_are_refused_clearly(tmp_path: Path) -> None:
    for version in (0, -1, 99):
        path = tmp_path / f"v{version}.sqlite"
        MemoryStore(path).close()
        with sqlite3.connect(path) as conn:
            conn.execute("update schema_version set version = ?", [version])
        expected = "newer than this escagent" if version > 0 else "no escagent ever wrote"
        for read_only in (True, False):
            with pytest.raises(MemoryStoreError, match=expected):
                MemoryStore(path, read_only=read_only)
        result = _memory_cli("show", "--memory-db", str(path))
        assert result.exit_code == 2 and expected in result.output


def test_show_of_a_memory_writes_nothing(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite"
    mem = Memory.open(path, "m")
    mem.store.put_rules("m", [(parse_rule("passable(brown)"), "given", "test", "")], "import", "")
    mem.store.close()
    with sqlite3.connect(path) as conn:
        conn.execute("pragma wal_checkpoint(truncate)")
    before = path.read_bytes()
    for command in ("show", "history", "export"):
        result = _memory_cli(command, "--memory-db", str(path), "--memory", "m")
        assert result.exit_code == 0, result.output
    assert path.read_bytes() == before


def test_a_world_model_from_a_missing_memory_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite"
    Memory.open(path, "real").store.close()
    for spec, why in (
        (f"memory:{path}::typo", "has no memory 'typo'"),
        (f"memory:{tmp_path / 'nowhere.sqlite'}::real", "no memory database at"),
    ):
        result = CliRunner().invoke(
            app,
            ["run", "--agent", "feedback", "--backend", "scripted", "--nlwm", spec, "--no-png"],
        )
        assert result.exit_code == 2 and why in result.output, result.output
    assert not (tmp_path / "nowhere.sqlite").exists()
