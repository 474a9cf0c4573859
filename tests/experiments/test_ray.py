"""``--engine ray`` on a loopback Ray cluster (one instance shared by the module, 2 CPUs, no
dashboard): the same rows as the local engine, a second node, ``kill -9`` of the driver then resume,
a worker that dies mid-episode, servers routed from Ray tasks."""

from __future__ import annotations

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from escagent.experiments import EpisodeStore, expand, parse_config, run_sweep
from tests.backends.ollama_standin import Behaviour, standin_server
from tests.freeze.test_behaviour_freeze import normalise

from .conftest import RIGHT_14, small_grid
from .raycluster import RAY_ENV, RayCluster, kill_tagged, start_head, tagged_processes

pytest.importorskip("ray")
pytestmark = pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")
ESCAGENT = str(Path(sys.executable).with_name("escagent"))
#: Bound of every wait on the cluster or a sweep (a hung Ray must fail the test, not the suite).
WAIT_S = 240.0


@pytest.fixture(scope="module")
def cluster() -> Iterator[RayCluster]:
    # Ray's sockets live under its temp dir and a socket path may not pass 107 bytes, so the
    # folder is a short temporary one (removed afterwards), not pytest's deep tmp_path.
    folder = Path(tempfile.mkdtemp(prefix="esray-"))
    try:
        with pytest.MonkeyPatch.context() as patch:
            for name, value in RAY_ENV.items():
                patch.setenv(name, value)
            head = start_head(folder, num_cpus=2)
            try:
                yield head
            finally:
                head.stop()
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _rows(db: Path) -> dict[str, Any]:
    store = EpisodeStore(db, create=False)
    try:
        return {str(r["key"]): normalise(dict(r), "", row=True) for r in store.episodes()}
    finally:
        store.close()


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=30) as conn:
            return int(conn.execute("select count(*) from episodes").fetchone()[0])
    except sqlite3.OperationalError:  # killed before the tables were made
        return 0


def test_rows_equal_the_local_engine(cluster: RayCluster, tmp_path: Path) -> None:
    config = parse_config(small_grid())
    local = run_sweep(config, tmp_path / "local.sqlite", workers=1)
    events: list[str] = []
    ray = run_sweep(
        config,
        tmp_path / "ray.sqlite",
        workers=2,
        engine="ray",
        address=cluster.address,
        on_event=lambda kind, cell, info: events.append(kind),
    )
    assert local.finished == ray.finished == len(expand(config)) and ray.failed == 0
    local_rows, ray_rows = _rows(tmp_path / "local.sqlite"), _rows(tmp_path / "ray.sqlite")
    assert local_rows == ray_rows
    assert events[0] == "start" and events.count("done") == ray.finished
    assert events.count("begin") == ray.finished


def test_a_worker_that_dies_mid_episode_is_recorded(cluster: RayCluster, tmp_path: Path) -> None:
    data = small_grid(levels=["lvl_1", "lvl_3", "lvl_5"], seeds=[0, 1])
    data["agents"] = [{"name": "tests.experiments.crash_agent:CrashingAgent", "label": "crash"}]
    data["axes"] = {}
    config = parse_config(data, allow_import=True)
    db = tmp_path / "crash.sqlite"
    result = run_sweep(config, db, workers=2, engine="ray", address=cluster.address)
    assert result.finished == 4 and result.failed == 2  # lvl_3 killed its worker each time
    assert {kind for _, kind, _ in result.failures} == {"worker_died"}
    assert all("Ray worker died" in reason for _, _, reason in result.failures)
    store = EpisodeStore(db)
    assert {r["level"] for r in store.episodes()} == {"lvl_1", "lvl_5"}
    assert store.failure_counts() == {
        c.key: 1 for c in expand(config) if c.level == "lvl_3"
    }  # attributed to exactly the cells that were playing, retried on resume
    store.close()


def _big_grid() -> dict[str, Any]:
    return {
        "name": "ray-killed",
        "levels": ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"],
        "seeds": {"start": 0, "count": 25},
        "agents": [{"name": "random", "options": {"max_steps": 200}}],
    }


def test_kill_9_of_the_driver_then_resume(cluster: RayCluster, tmp_path: Path) -> None:
    path = tmp_path / "killed.yaml"
    path.write_text(yaml.safe_dump(_big_grid()), encoding="utf-8")
    db = tmp_path / "killed.sqlite"
    total = len(expand(parse_config(_big_grid())))
    command = [ESCAGENT, "sweep", str(path), "--out", str(db), "--engine", "ray"]
    command += ["--address", cluster.address, "--workers", "2"]
    tag = f"escagent-ray-driver-{uuid.uuid4().hex}"
    driver = subprocess.Popen(
        command,
        env=cluster.env(tag),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + WAIT_S
        while _count(db) < 5 and driver.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert driver.poll() is None, "the sweep ended before it could be killed"
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait(timeout=30)
    finally:
        kill_tagged(tag)  # the driver's own processes only; the cluster keeps running
    stored = _count(db)
    assert 5 <= stored < total
    resumed = subprocess.run(
        command, env=cluster.env(), capture_output=True, text=True, timeout=WAIT_S
    )
    assert resumed.returncode == 0, resumed.stderr
    with sqlite3.connect(db) as conn:
        keys = [r[0] for r in conn.execute("select key from episodes")]
        failures = conn.execute("select count(*) from failures").fetchone()[0]
    assert len(keys) == len(set(keys)) == total and failures == 0
    assert f"{total}/{total} done" in resumed.stderr and not tagged_processes(tag)


def test_servers_are_routed_from_ray_tasks_on_two_nodes(
    cluster: RayCluster, tmp_path: Path
) -> None:
    node = cluster.add_node(num_cpus=1)
    try:
        reply = Behaviour(content=json.dumps(RIGHT_14), delay_s=0.4)
        with standin_server(["tiny:1b"], default=reply) as up, standin_server(["tiny:1b"]) as down:
            down.go_down()
            data = {
                "name": "ray-routed",
                "levels": ["lvl_1", "lvl_5"],
                "seeds": {"start": 0, "count": 3},
                "agents": ["single-shot"],
                "axes": {
                    "models": [
                        {
                            "label": "tiny",
                            "backend": "ollama",
                            "model": "tiny:1b",
                            "servers": [down.host, {"url": up.host, "max_concurrency": 3}],
                        }
                    ]
                },
            }
            nodes: set[str] = set()

            def on_event(kind: str, cell: Any, info: dict[str, Any]) -> None:
                if kind == "done":
                    nodes.add(str(info.get("node")))

            result = run_sweep(
                parse_config(data),
                tmp_path / "routed.sqlite",
                workers=3,
                engine="ray",
                address=cluster.address,
                on_event=on_event,
            )
        assert result.finished == 6 and result.failed == 0 and result.moved >= 1
        assert up.served == 6 and up.peak <= 3 and not down.requests
        assert len(nodes) == 2  # the tasks ran on both nodes
    finally:
        cluster.remove(node)
