"""Running sweeps: every episode recorded once, resumable, failures recorded and retried."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from typer.testing import CliRunner

from escagent.cli import app
from escagent.experiments import EpisodeStore, expand, load_config, parse_config, plan, run_sweep
from escagent.types import EpisodeRecord

from .conftest import scripted_model, small_grid


def _rows(db: Path) -> list[dict[str, object]]:
    store = EpisodeStore(db, create=False)
    try:
        return list(store.episodes())
    finally:
        store.close()


def test_sweep_records_every_episode_once(tmp_path: Path) -> None:
    config = parse_config(small_grid())
    db = tmp_path / "s.sqlite"
    events: list[str] = []
    result = run_sweep(config, db, workers=2, on_event=lambda kind, cell, info: events.append(kind))
    cells = expand(config)
    rows = _rows(db)
    assert result.finished == len(cells) == 12 and result.failed == 0
    assert sorted(r["key"] for r in rows) == sorted(c.key for c in cells)
    assert events.count("done") == 12 and events.count("begin") == 12
    by_agent = {(r["agent"], r["level"]): r for r in rows}
    solved = by_agent[("single-shot", "lvl_1")]
    assert solved["completed"] == 1 and solved["steps"] == 14 and solved["llm_calls"] == 1
    assert solved["thesis_completed"] == 1 and solved["model"] == "script"
    record = EpisodeRecord.model_validate_json(str(solved["record"]))
    assert record.actions == [2] * 14 and record.turns[0].call is not None
    lvl5 = by_agent[("single-shot", "lvl_5")]
    assert lvl5["completed"] == 1 and json.loads(str(lvl5["interaction"])) == {"key_keydoor": True}
    assert all(r["prompt"] is None for r in rows if r["agent"] == "random")
    # a second run finds nothing to do and changes nothing
    again = run_sweep(config, db, workers=2)
    assert again.finished == 0 and len(_rows(db)) == 12


def test_store_never_duplicates(tmp_path: Path) -> None:
    config = parse_config(small_grid())
    db = tmp_path / "s.sqlite"
    run_sweep(config, db, workers=1)
    store = EpisodeStore(db)
    row = next(store.episodes())
    assert store.add_episode({**row, "steps": 999}) is False
    assert store.count() == 12 and next(store.episodes())["steps"] == row["steps"]
    assert store.db.journal_mode == "wal"
    store.close()


def test_failures_are_recorded_retried_and_given_up(tmp_path: Path) -> None:
    data = small_grid(failure_kinds=["invalid_json"], max_attempts=2)
    data["agents"] = [{"name": "single-shot"}]
    data["axes"] = {"models": [scripted_model("not json")]}
    config = parse_config(data)
    db = tmp_path / "f.sqlite"
    first = run_sweep(config, db, workers=2)
    assert first.finished == 0 and first.failed == 4
    assert {kind for _, kind, _ in first.failures} == {"invalid_json"}
    store = EpisodeStore(db)
    assert store.count() == 0 and store.count("failures") == 4
    reasons = [r["reason"] for r in store.db.query("select reason from failures")]
    assert all("turn 0:" in r for r in reasons)
    assert len(plan(config, store).open_units) == 4  # retried on resume
    store.close()
    second = run_sweep(config, db, workers=1)
    assert second.failed == 4
    store = EpisodeStore(db)
    the_plan = plan(config, store)
    assert the_plan.open_units == [] and len(the_plan.given_up) == 4  # max_attempts reached
    assert len(plan(config, store, retry_failed=True).open_units) == 4
    assert {r["attempt"] for r in store.db.query("select attempt from failures")} == {1, 2}
    store.close()


def test_a_failing_agent_does_not_stop_the_sweep(tmp_path: Path) -> None:
    data = small_grid()
    # an exhausted script raises inside the backend: an exception of the agent, per episode
    data["axes"] = {"models": [{"backend": "scripted", "options": {"replies": []}}]}
    config = parse_config(data)
    result = run_sweep(config, tmp_path / "x.sqlite", workers=1)
    assert result.finished == 4 and result.failed == 4  # random played on, single-shot failed
    assert {kind for _, kind, _ in result.failures} == {"exception"}
    assert all("ScriptExhausted" in reason for _, _, reason in result.failures)


def test_unavailable_backend_stops_the_sweep_with_its_message(tmp_path: Path) -> None:
    data = small_grid()
    data["agents"] = [{"name": "single-shot"}]
    data["axes"] = {
        "models": [{"backend": "ollama", "model": "m", "options": {"host": "http://127.0.0.1:9"}}]
    }
    result = run_sweep(parse_config(data), tmp_path / "u.sqlite", workers=1)
    assert result.aborted is not None and "Ollama" in result.aborted
    assert result.finished == 0


def test_curriculum_carries_one_memory_file_per_chain(tmp_path: Path) -> None:
    data = small_grid(levels=["lvl_1", "lvl_3"], curriculum=True)
    data["agents"] = [{"name": "random", "axes": [], "options": {"max_steps": 20}}]
    config = parse_config(data)
    db = tmp_path / "c" / "c.sqlite"
    result = run_sweep(config, db, workers=2)
    rows = _rows(db)
    assert result.finished == 4
    for seed in (0, 1):
        mine = sorted((r for r in rows if r["seed"] == seed), key=lambda r: int(r["position"]))
        assert [r["level"] for r in mine] == ["lvl_1", "lvl_3"]
        assert len({r["chain"] for r in mine}) == 1


def test_memory_snapshot_restores_an_interrupted_step(tmp_path: Path) -> None:
    import sqlite3

    from escagent.experiments.worker import prepare_memory

    db = tmp_path / "m.sqlite"
    options = {"memory_db": str(db)}
    prepare_memory(options, 0)  # no memory yet: remembered as absent
    with sqlite3.connect(db) as conn:
        conn.execute("create table facts (x)")
        conn.execute("insert into facts values (1)")
    prepare_memory(options, 0)  # step 0 again (interrupted): back to no memory
    assert not db.exists()
    with sqlite3.connect(db) as conn:
        conn.execute("create table facts (x)")
        conn.execute("insert into facts values (1)")
    prepare_memory(options, 1)  # step 1 first try: snapshot taken
    with sqlite3.connect(db) as conn:
        conn.execute("insert into facts values (2)")
    prepare_memory(options, 1)  # step 1 retried: the partial write is gone
    with sqlite3.connect(db) as conn:
        assert conn.execute("select x from facts").fetchall() == [(1,)]


def test_cli_dry_run_and_run(write_config: Callable[..., Path], tmp_path: Path) -> None:
    path = write_config(small_grid())
    db = tmp_path / "cli.sqlite"
    runner = CliRunner()
    dry = runner.invoke(app, ["sweep", str(path), "--out", str(db), "--dry-run"])
    assert dry.exit_code == 0, dry.output
    assert "small: 12 episodes" in dry.output and "done 0/12, to run 12" in dry.output
    assert not db.exists()
    run = runner.invoke(
        app, ["sweep", str(path), "--out", str(db), "-w", "2", "--set", "seeds.count=1"]
    )
    assert run.exit_code == 0, run.output
    assert "6 episodes in" in run.output
    dry = runner.invoke(app, ["sweep", str(path), "--out", str(db), "--dry-run"])
    assert "done 6/12, to run 6" in dry.output
    done = runner.invoke(app, ["sweep", str(path), "--out", str(db)])
    assert done.exit_code == 0 and "6 episodes in" in done.output
    assert (
        "all 12/12 episodes are done"
        in runner.invoke(app, ["sweep", str(path), "--out", str(db)]).output
    )


def test_cli_reports_config_errors_without_traceback(write_config: Callable[..., Path]) -> None:
    path = write_config(small_grid(levels=["lvl_404"]))
    result = CliRunner().invoke(app, ["sweep", str(path), "--dry-run"])
    assert result.exit_code == 2
    assert "config error" in result.output and "levels.0: 'lvl_404'" in result.output
    assert "Traceback" not in result.output


def test_cli_lists_shipped_configs() -> None:
    result = CliRunner().invoke(app, ["sweep", "--list"])
    assert result.exit_code == 0
    assert "thesis-single-shot" in result.output and "432" in result.output


def test_load_config_by_shipped_name() -> None:
    assert load_config("thesis-lvl5-variants").seed_list == list(range(80))


def test_a_dying_worker_is_recorded_and_replaced(tmp_path: Path) -> None:
    data = small_grid(levels=["lvl_1", "lvl_3", "lvl_5"], seeds=[0, 1, 2])
    data["agents"] = [{"name": "tests.experiments.crash_agent:CrashingAgent", "label": "crash"}]
    data["axes"] = {}
    config = parse_config(data, allow_import=True)
    db = tmp_path / "crash.sqlite"
    result = run_sweep(config, db, workers=2)
    assert result.finished == 6 and result.failed == 3  # lvl_3 killed its worker each time
    assert {kind for _, kind, _ in result.failures} == {"worker_died"}
    assert all("exit code 3" in reason for _, _, reason in result.failures)
    store = EpisodeStore(db)
    assert store.count() == 6 and {r["level"] for r in store.episodes()} == {"lvl_1", "lvl_5"}
    assert set(store.failure_counts().values()) == {1}
    store.close()


def test_an_episode_does_not_inherit_its_workers_private_memory(tmp_path: Path) -> None:
    """Workers reuse agent objects; a memory agent without memory_db carried its private memory
    from one episode to the next, so the same cell played 58 steps fresh and 26 after itself."""
    from escagent.experiments.grid import Cell
    from escagent.experiments.worker import CellRunner

    def played(runner: CellRunner, seed: int) -> dict[str, object]:
        cell = Cell("e", "explorer", "explorer", {}, "lvl_3", seed, {}, key=f"k{seed}")
        status, out = runner.play(cell, 0)
        assert status == "done", out
        record = json.loads(out["row"]["record"])
        record.pop("seconds")
        record["config"].pop("run_id")  # random per run, as in the provenance below
        for verified in record["extra"]["gold_verified_at"]:
            verified.pop("run_id")
        return record

    worker = CellRunner(str(tmp_path), set(), 0)
    first = played(worker, 0)
    assert played(worker, 1)["extra"]["tests"]  # the next episode tests again: nothing carried
    assert played(worker, 0) == first == played(CellRunner(str(tmp_path), set(), 1), 0)
