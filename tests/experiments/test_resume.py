"""A sweep killed with SIGKILL at random moments, several times, and resumed, ends with exactly
the grid's episodes, each once; its workers die with it; Ctrl-C stops it cleanly."""

from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest

from escagent.experiments import expand, load_config

from ..backends.ollama_standin import Behaviour, standin_server
from .conftest import scripted_model

ESCAGENT = str(Path(sys.executable).with_name("escagent"))


def _grid(seeds: int) -> dict[str, object]:
    return {
        "name": "killed",
        "levels": ["lvl_1", "lvl_3", "lvl_5"],
        "seeds": {"start": 0, "count": seeds},
        "agents": ["random", "single-shot"],
        "axes": {"models": [scripted_model()]},
    }


def _keys(db: Path) -> list[str]:
    if not db.exists():
        return []
    with sqlite3.connect(db, timeout=30) as conn:
        try:
            return [r[0] for r in conn.execute("select key from episodes")]
        except sqlite3.OperationalError:  # killed before the tables were made
            return []


def _tagged_processes(tag: str) -> list[int]:
    """Processes whose environment carries ``tag`` (the sweep and its workers)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if tag.encode() in (entry / "environ").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _start(path: Path, db: Path, tag: str) -> subprocess.Popen[bytes]:
    env = {**os.environ, "ESCAGENT_TEST_TAG": tag}
    return subprocess.Popen(
        [ESCAGENT, "sweep", str(path), "--out", str(db), "--workers", "2"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


#: Runs the rest of its argv with SIGINT at its default disposition. A process started from a
#: shell without job control in the background (``pytest ... &`` in a script, as CI runners
#: often do) inherits SIGINT *ignored*, and Python then installs no KeyboardInterrupt handler: the
#: sweep would never see the test's Ctrl-C. ``exec`` keeps the restored default.
_DEFAULT_SIGINT = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execv(sys.argv[1], sys.argv[1:])"
)


def _with_ctrl_c(argv: list[str]) -> list[str]:
    """``argv`` run so that SIGINT reaches it as Ctrl-C whatever this process inherited."""
    return [sys.executable, "-c", _DEFAULT_SIGINT, *argv]


def _wait_gone(tag: str, timeout: float = 120.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while (alive := _tagged_processes(tag)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")
def test_sigkill_several_times_then_resume(
    write_config: Callable[..., Path], tmp_path: Path
) -> None:
    path = write_config(_grid(seeds=80))
    expected = sorted(c.key for c in expand(load_config(path)))
    db = tmp_path / "killed.sqlite"
    rng = random.Random(6)
    tag = f"escagent-kill-{uuid.uuid4().hex}"
    counts: list[int] = []
    kills = 0
    while kills < 4:
        proc = _start(path, db, tag)
        if kills == 0:
            time.sleep(rng.uniform(0.2, 1.0))  # during start-up, before any episode
        else:
            # mid-work: after a random number of further episodes, at a random instant
            target = len(_keys(db)) + rng.randint(5, 60)
            deadline = time.monotonic() + 120
            while len(_keys(db)) < target and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(rng.uniform(0.0, 0.3))
        if proc.poll() is not None:
            break  # finished before the kill: the grid was done
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        kills += 1
        assert _wait_gone(tag) == [], "workers outlived the killed sweep"
        keys = _keys(db)
        assert len(keys) == len(set(keys))
        assert set(keys) <= set(expected)
        counts.append(len(keys))
    assert kills >= 3, f"the sweep finished too early to be killed repeatedly ({counts})"
    assert counts == sorted(counts), "a finished episode was lost"
    assert any(0 < n < len(expected) for n in counts), counts
    final = _start(path, db, tag)
    assert final.wait(timeout=1200) == 0  # a hang guard only
    keys = _keys(db)
    assert sorted(keys) == expected  # exactly the grid's episodes, each once
    assert _wait_gone(tag) == []


def test_ctrl_c_stops_and_resume_finishes(
    write_config: Callable[..., Path], tmp_path: Path
) -> None:
    """The single-shot episodes call a stand-in Ollama server that answers ``ANSWERED`` requests
    and holds the rest: the sweep cannot finish before Ctrl-C however slow or fast the machine
    is, and the test waits on the store (rows), never on the clock."""
    answered = 4
    reply = json.dumps({"plan": "go right", "actionSeq": [0] * 14})
    with standin_server(["tiny:1b"]) as server:
        server.default = Behaviour(content=reply)
        server.answer_limit = answered
        grid = _grid(seeds=40)
        grid["axes"] = {
            "models": [
                {"label": "standin", "backend": "ollama", "model": "tiny:1b",
                 "options": {"host": server.host}},
            ]
        }  # fmt: skip
        path = write_config(grid)
        expected = sorted(c.key for c in expand(load_config(path)))
        db = tmp_path / "int.sqlite"
        tag = f"escagent-int-{uuid.uuid4().hex}"
        env = {**os.environ, "ESCAGENT_TEST_TAG": tag}
        proc = subprocess.Popen(
            _with_ctrl_c([ESCAGENT, "sweep", str(path), "--out", str(db), "-w", "2"]),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        try:
            # Random episodes need no server; single-shot calls past the first `answered` are
            # held. Once one is held the sweep cannot finish, so the only thing to wait for is a
            # stored row and a held call. Every bound below guards against a hang, not slowness.
            deadline = time.monotonic() + 600
            while not (_keys(db) and server.answered > answered) and proc.poll() is None:
                assert time.monotonic() < deadline, "no held model call after 10 minutes"
                time.sleep(0.1)
            assert proc.poll() is None, proc.communicate()[0].decode()
            proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=600)
        finally:
            if proc.poll() is None:  # a failed assertion above: leave no sweep behind
                proc.kill()
                proc.wait()
        assert proc.returncode == 130, out.decode()
        assert b"interrupted" in out and b"Traceback" not in out
        assert _wait_gone(tag) == []
        partial = _keys(db)
        assert 0 < len(partial) < len(expected)
        server.release.set()
        server.answer_limit = None
        resumed = subprocess.run(
            [ESCAGENT, "sweep", str(path), "--out", str(db), "-w", "2"],
            capture_output=True,
            timeout=1200,  # a hang guard: 236 episodes on a loaded machine take a minute
        )
        assert resumed.returncode == 0, resumed.stderr.decode()
        assert sorted(_keys(db)) == expected
