"""The SQLite store: concurrent writers, schema checks, versions, export/import, forget, fork."""

from __future__ import annotations

import json
import multiprocessing as mp
import sqlite3
from pathlib import Path

import pytest
from escagent.levels import load_level
from escagent.memory import (
    Memory,
    MemoryImportError,
    MemoryStore,
    MemoryStoreError,
    Policy,
    Provenance,
    parse_rule,
)
from escagent.memory.store import SCHEMA_VERSION
from sqlite_utils import Database

from .memory_helpers import INTO_BROWN, ONTO_BUTTON, run_memory

WORKERS = 4
WRITES = 40


def _writer(path: str, worker: int, queue: mp.Queue) -> None:  # type: ignore[type-arg]
    try:
        store = MemoryStore(path, timeout=5.0)
        shared = parse_rule("passable(brown)")
        own = parse_rule(f"blocks({['grey', 'blue', 'cyan', 'yellow'][worker]})")
        for i in range(WRITES):
            where = Provenance(run_id=f"w{worker}", level="lvl_1", episode=0, step=i)
            for rule in (shared, own):
                store.record(
                    "shared", [(rule, 1, f"worker {worker} write {i}")], where, Policy(),
                    create=[rule],
                )  # fmt: skip
        store.close()
        queue.put((worker, None))
    except Exception as err:  # reported to the parent, which fails the test
        queue.put((worker, repr(err)))


def test_concurrent_writers_lose_nothing(tmp_path: Path) -> None:
    path = str(tmp_path / "shared.db")
    MemoryStore(path).close()
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(path, w, queue)) for w in range(WORKERS)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    assert sorted(results) == [(w, None) for w in range(WORKERS)]
    store = MemoryStore(path)
    brown = store.rule("shared", parse_rule("passable(brown)"))
    assert brown is not None and brown.confirmations == WORKERS * WRITES
    assert brown.status == "verified"
    assert len(store.evidence("shared")) == 2 * WORKERS * WRITES
    for colour in ("grey", "blue", "cyan", "yellow"):
        rec = store.rule("shared", parse_rule(f"blocks({colour})"))
        assert rec is not None and rec.confirmations == WRITES and rec.status == "verified"
    versions = store.versions("shared")
    assert [v.version for v in versions] == list(range(1, 1 + 1 + WORKERS))
    assert sorted(r for v in versions for r in v.rules_changed) == sorted(
        ["passable(brown)", "blocks(grey)", "blocks(blue)", "blocks(cyan)", "blocks(yellow)"]
    )
    assert len(versions[-1].rules) == 5


def test_an_ordinary_sqlite_file_in_wal_mode(tmp_path: Path) -> None:
    path = tmp_path / "m.db"
    mem = Memory.open(path, "lvl1")
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    db = Database(path)
    assert db.journal_mode == "wal"
    tables = {"memories", "hypotheses", "discoveries", "evidence", "versions", "schema_version"}
    assert tables <= set(db.table_names())
    assert [r["rule"] for r in db["discoveries"].rows] == ["passable(brown)"]
    assert next(db.query("SELECT version FROM schema_version"))["version"] == SCHEMA_VERSION


def test_schema_checks(tmp_path: Path) -> None:
    newer = tmp_path / "newer.db"
    MemoryStore(newer).close()
    conn = sqlite3.connect(newer)
    conn.execute("UPDATE schema_version SET version = ?", [SCHEMA_VERSION + 1])
    conn.commit()
    conn.close()
    with pytest.raises(MemoryStoreError, match="newer than this escagent"):
        MemoryStore(newer)
    junk = tmp_path / "junk.db"
    junk.write_text("this is not a database " * 100)
    with pytest.raises(MemoryStoreError, match="not a usable memory database"):
        MemoryStore(junk)


def test_export_import_round_trip(tmp_path: Path) -> None:
    store = MemoryStore(tmp_path / "m.db")
    src = Memory(store, "src")
    run_memory(src, load_level("lvl_3"), ONTO_BUTTON)
    src.propose("blocks(blue)", test="walk into blue")
    src.propose("passable(orange)")
    run_memory(src, load_level("lvl_3"), [2, 2, 2, 2])  # pushes: refutes passable(orange)
    data = json.loads(json.dumps(src.export()))
    assert data["format"] == "escagent-memory" and data["world_model"] == src.world_model_text()
    other = MemoryStore(tmp_path / "other.db")
    dst = Memory(other, "dst")
    imported, skipped = dst.import_data(data)
    assert skipped == ["passable(orange)"]
    assert set(imported) == {r["rule"] for r in data["rules"]} - {"passable(orange)"}
    assert dst.world_model_text() == src.world_model_text()
    assert {r.status for r in dst.rules()} == {"given", "hypothesis"}
    assert dst.status("blocks(blue)") == "hypothesis"
    assert dst.history()[-1].change == "imported"
    # re-exporting the import and importing it again changes nothing
    again, _ = dst.import_data(dst.export())
    assert again == []
    # the environment confirms a given rule
    run_memory(dst, load_level("lvl_3"), ONTO_BUTTON)
    assert dst.status("pushable(orange)") == "verified"


def test_import_errors_are_clear(tmp_path: Path) -> None:
    mem = Memory.open(tmp_path / "m.db")
    with pytest.raises(MemoryImportError, match=r"rules\[1\].*unknown form"):
        mem.import_data(["passable(brown)", "brown is a false wall"])
    with pytest.raises(MemoryImportError, match="format"):
        mem.import_data({"format": "something-else", "rules": []})
    assert mem.rules() == []


def test_forget(tmp_path: Path) -> None:
    mem = Memory.open(tmp_path / "m.db")
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    assert mem.forget("passable(brown)")
    assert mem.status("passable(brown)") is None
    assert mem.discoveries() == [] and mem.store.evidence(mem.name) == []
    assert mem.world_model_text() == ""
    assert mem.history()[-1].change == "forgotten"
    assert not mem.forget("passable(brown)")
    # the environment can teach it again
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    assert mem.status("passable(brown)") == "verified"


def test_fork_from_a_version(tmp_path: Path) -> None:
    store = MemoryStore(tmp_path / "m.db")
    mem = Memory(store, "main")
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    run_memory(mem, load_level("lvl_3"), ONTO_BUTTON, episode=1)
    first = mem.history()[0]
    assert first.rules == ["passable(brown)"]
    fork = Memory.fork(store, "main", "early", version=first.version)
    assert [r.text for r in fork.verified()] == ["passable(brown)"]
    [d] = fork.discoveries()
    assert d.level == "lvl_1" and d.step == 4
    assert fork.history()[0].change == "forked" and "main@1" in fork.history()[0].cause
    with pytest.raises(ValueError, match="already exists"):
        Memory.fork(store, "main", "early")
    assert store.memories() == ["early", "main"]


def test_default_path(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from escagent.memory import default_db_path

    monkeypatch.setenv("ESCAGENT_MEMORY_DB", str(tmp_path / "x.db"))
    assert default_db_path() == tmp_path / "x.db"
    monkeypatch.delenv("ESCAGENT_MEMORY_DB")
    path = default_db_path()
    assert path.name == "memory.db" and "escagent" in str(path)
    mem = Memory.open(":memory:")  # a private database, nothing on disk
    run_memory(mem, load_level("lvl_1"), INTO_BROWN)
    assert mem.status("passable(brown)") == "verified"
