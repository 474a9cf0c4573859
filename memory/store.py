"""The memory store: one SQLite file (through sqlite-utils) holding named memories.

Tables (an ordinary database: open it with ``sqlite-utils`` or Datasette):

* ``memories``: the named memories (namespaces) runs read and write;
* ``hypotheses``: every rule a memory holds, whatever its status, with evidence counts;
* ``discoveries``: rules that were verified, with where they were first verified (and retracted);
* ``evidence``: each confirming or contradicting observation (run, level, episode, step);
* ``versions``: the world model text after every change, with what caused it;
* ``schema_version``: the layout version, checked (and migrated) on open.

Concurrency: WAL mode, a busy timeout, and every write is one ``BEGIN IMMEDIATE`` transaction that
takes the write lock before reading what it updates (counts are incremented in SQL), retried with
backoff if the lock stays taken; several processes can write one memory at once without losing an
update or seeing "database is locked".
"""

from __future__ import annotations

import json
import os
import random
import sqlite3
import time
from collections.abc import Callable, Iterable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeVar

from sqlite_utils import Database

from .records import (
    IN_WORLD_MODEL,
    DiscoveryRecord,
    EvidenceRecord,
    Policy,
    Provenance,
    RuleRecord,
    Status,
    StatusChange,
    VersionRecord,
    next_status,
)
from .rules import Rule, parse_rule, sort_rules
from .schema import MIGRATIONS, SCHEMA_VERSION, create_schema

DEFAULT_MEMORY = "default"
ENV_DB = "ESCAGENT_MEMORY_DB"
T = TypeVar("T")


class MemoryStoreError(RuntimeError):
    """The database cannot be used (not SQLite, newer schema, locked for too long)."""


def default_db_path() -> Path:
    """``$ESCAGENT_MEMORY_DB`` if set, else ``memory.db`` in the user's data folder."""
    env = os.environ.get(ENV_DB)
    if env:
        return Path(env).expanduser()
    from platformdirs import user_data_dir

    return Path(user_data_dir("escagent", appauthor=False)) / "memory.db"


#: The ``--memory-db`` value naming the user's shared memory (:func:`default_db_path`).
GLOBAL_DB = "global"


class MemoryLocationError(ValueError):
    """A command that reads or imports a memory was not told which database to use."""


def chosen_db_path(db: str | Path | None, option: str = "--memory-db") -> Path:
    """The memory database a command reading or importing a memory was asked for: a file, the
    user's shared memory when asked for by name (``global``) or by setting ``$ESCAGENT_MEMORY_DB``,
    and otherwise none: :class:`MemoryLocationError` says how to choose (the shared file is
    never read or written unasked). ``option`` is how the message names the choice."""
    if db is not None and str(db) == GLOBAL_DB:
        return default_db_path()
    if db is not None and str(db):
        return Path(db).expanduser()
    env = os.environ.get(ENV_DB)
    if env:
        return Path(env).expanduser()
    from platformdirs import user_data_dir

    shared = Path(user_data_dir("escagent", appauthor=False)) / "memory.db"
    example = option.replace("FILE", "global") if "FILE" in option else f"{option} global"
    given = option if "FILE" in option else f"{option} FILE"
    raise MemoryLocationError(
        f"which memory database? give {given} (the file an agent run wrote with --memory-db "
        f"FILE), {example} for your shared memory ({shared}), or set {ENV_DB}"
    )


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _locked(err: sqlite3.OperationalError) -> bool:
    text = str(err).lower()
    return "locked" in text or "busy" in text


class MemoryStore:
    """A memory database. ``path`` None: :func:`default_db_path`.

    Args:
        path: the SQLite file (created with its folder if missing); ``":memory:"`` for a private
            in-memory database (an agent run without a memory file).
        timeout: seconds a write waits for the lock (busy timeout) before retrying.
        retries: how many times a write is retried when the lock stays taken.
    """

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        timeout: float = 30.0,
        retries: int = 20,
        read_only: bool = False,
    ) -> None:
        in_memory = str(path) == ":memory:"
        self.path = Path(path).expanduser() if path is not None else default_db_path()
        self.retries = retries
        self.read_only = read_only and not in_memory
        if self.read_only and not self.path.is_file():
            raise MemoryStoreError(f"no memory database at {self.path}")
        if not in_memory and not self.read_only:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            if self.read_only:  # nothing is ever written: no journal change, no migration
                uri = f"{self.path.resolve().as_uri()}?mode=ro"
                conn = sqlite3.connect(uri, uri=True, timeout=timeout, isolation_level=None)
            else:
                conn = sqlite3.connect(str(self.path), timeout=timeout, isolation_level=None)
        except sqlite3.DatabaseError as err:
            raise MemoryStoreError(f"{self.path}: cannot open it as SQLite ({err})") from None
        self.conn = conn
        self.db = Database(conn)
        try:
            conn.execute(f"PRAGMA busy_timeout = {int(timeout * 1000)}")
            if self.read_only:
                self._check_version(self._layout_version())
            else:
                self._retry(self._enable_wal)
                conn.execute("PRAGMA synchronous = NORMAL")
                self._write(self._migrate)
        except MemoryStoreError:
            conn.close()
            raise
        except sqlite3.DatabaseError as err:
            conn.close()
            raise MemoryStoreError(
                f"{self.path} is not a usable memory database ({err}); pass another "
                "--memory-db or move this file away"
            ) from None

    # ------------------------------------------------------------------ plumbing
    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> MemoryStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _enable_wal(self) -> None:
        mode = self.conn.execute("PRAGMA journal_mode").fetchone()[0]
        if str(mode).lower() != "wal":
            self.conn.execute("PRAGMA journal_mode = WAL")

    def _retry(self, fn: Callable[[], T]) -> T:
        delay = 0.005
        for attempt in range(self.retries + 1):
            try:
                return fn()
            except sqlite3.OperationalError as err:
                if not _locked(err) or attempt == self.retries:
                    if _locked(err):
                        raise MemoryStoreError(
                            f"{self.path} stayed locked after {self.retries} retries; another "
                            "process holds it for too long"
                        ) from None
                    raise
                time.sleep(delay * (1 + random.random()))
                delay = min(delay * 2, 0.5)
        raise AssertionError("unreachable")

    def _write(self, fn: Callable[[], T]) -> T:
        """Run ``fn`` in one ``BEGIN IMMEDIATE`` transaction, retrying while the lock is taken."""

        def attempt() -> T:
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                result = fn()
                self.conn.execute("COMMIT")
                return result
            except BaseException:
                if self.conn.in_transaction:
                    self.conn.execute("ROLLBACK")
                raise

        return self._retry(attempt)

    def _layout_version(self) -> int | None:
        """The memory layout version the file declares; None for an empty database. Raises
        :class:`MemoryStoreError` for another application's database (tables, no version)."""
        tables = self.db.table_names()
        if "schema_version" not in tables:
            if tables:
                shown = ", ".join(sorted(tables)[:8]) + (" ..." if len(tables) > 8 else "")
                raise MemoryStoreError(
                    f"{self.path} is not an escagent memory database (it holds the tables "
                    f"{shown} and no schema_version); pass another --memory-db"
                )
            return None
        row = self.db.execute("SELECT max(version), count(*) FROM schema_version").fetchone()
        try:
            return int(row[0]) if row[1] else 0
        except (TypeError, ValueError):
            return 0

    def _check_version(self, version: int | None) -> None:
        """Refuse a layout this escagent cannot use (or, read-only, cannot migrate)."""
        if version is None:
            raise MemoryStoreError(f"{self.path} is an empty database, not a memory database yet")
        if version < 1:
            raise MemoryStoreError(
                f"{self.path} declares memory schema version {version}, which no escagent ever "
                "wrote; the file is damaged or not a memory database"
            )
        if version > SCHEMA_VERSION:
            raise MemoryStoreError(
                f"{self.path} has memory schema {version}, newer than this escagent's "
                f"{SCHEMA_VERSION}; upgrade escagent to use it"
            )
        if self.read_only and version < SCHEMA_VERSION:
            raise MemoryStoreError(
                f"{self.path} has memory schema {version}; a read-only command does not migrate "
                f"it to {SCHEMA_VERSION}: run a writing command (e.g. an agent) on it first"
            )

    def _migrate(self) -> None:
        db = self.db
        version = self._layout_version()
        if version is None:
            create_schema(db)
            db.execute("INSERT INTO schema_version (version) VALUES (?)", [SCHEMA_VERSION])
            return
        self._check_version(version)
        while version < SCHEMA_VERSION:
            MIGRATIONS[version](db)
            version += 1
            db.execute("UPDATE schema_version SET version = ?", [version])

    # ------------------------------------------------------------------ memories
    def memories(self) -> list[str]:
        """Names of the memories in this database."""
        return [r["name"] for r in self.db.query("SELECT name FROM memories ORDER BY name")]

    def _ensure(self, memory: str) -> None:
        self.db.execute(
            "INSERT OR IGNORE INTO memories (name, created_at, description) VALUES (?, ?, '')",
            [memory, _now()],
        )

    def ensure_memory(self, memory: str) -> None:
        """Create ``memory`` if it does not exist."""
        self._write(lambda: self._ensure(memory))

    # ------------------------------------------------------------------ writes
    def record(
        self,
        memory: str,
        evidence: Iterable[tuple[Rule, int, str]],
        where: Provenance,
        policy: Policy,
        *,
        create: Iterable[Rule] = (),
    ) -> list[StatusChange]:
        """Store observations in one transaction: ``evidence`` (rule, +1/-1, detail) for rules,
        creating the induced rules in ``create`` first; statuses move by ``policy``."""
        items = list(evidence)
        created = list(create)
        if not items:
            return []
        return self._write(lambda: self._record(memory, items, created, where, policy))

    def record_with(
        self,
        memory: str,
        judge: Callable[[list[Rule]], tuple[list[Rule], list[tuple[Rule, int, str]]]],
        where: Provenance,
        policy: Policy,
    ) -> list[StatusChange]:
        """Like :meth:`record`, but ``judge`` receives the rules the memory holds *inside* the
        write transaction and returns (rules to create, evidence), so evidence is judged against
        exactly the rules other processes have committed."""

        def run() -> list[StatusChange]:
            held = [parse_rule(r[0]) for r in self.conn.execute(
                "SELECT rule FROM hypotheses WHERE memory = ?", [memory])]  # fmt: skip
            created, items = judge(held)
            if not items:
                return []
            return self._record(memory, items, created, where, policy)

        return self._write(run)

    def _record(
        self,
        memory: str,
        items: list[tuple[Rule, int, str]],
        created: list[Rule],
        where: Provenance,
        policy: Policy,
    ) -> list[StatusChange]:
        now = _now()
        self._ensure(memory)
        for rule in created:
            self._insert_rule(memory, rule, "induction", now)
        touched: dict[str, Rule] = {}
        for rule, sign, detail in items:
            text = rule.text
            column = "confirmations" if sign > 0 else "contradictions"
            cur = self.db.execute(
                f"UPDATE hypotheses SET {column} = {column} + 1, updated_at = ? "
                "WHERE memory = ? AND rule = ?",
                [now, memory, text],
            )
            if cur.rowcount == 0:
                continue  # not held (forgotten meanwhile)
            self.db.execute(
                "INSERT INTO evidence (memory, rule, sign, run_id, level, episode, step, llm_calls,"
                " detail, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [memory, text, sign, where.run_id, where.level, where.episode, where.step,
                 where.llm_calls, detail, now],
            )  # fmt: skip
            touched[text] = rule
        return self._settle(memory, touched, where, policy, now)

    def _settle(
        self,
        memory: str,
        touched: dict[str, Rule],
        where: Provenance,
        policy: Policy,
        now: str,
    ) -> list[StatusChange]:
        changes: list[StatusChange] = []
        for text in sorted(touched):
            row = self.db.execute(
                "SELECT status, confirmations, contradictions FROM hypotheses "
                "WHERE memory = ? AND rule = ?",
                [memory, text],
            ).fetchone()
            old: Status = row[0]
            new = next_status(old, row[1], row[2], policy)
            if new == old:
                continue
            self.db.execute(
                "UPDATE hypotheses SET status = ? WHERE memory = ? AND rule = ?",
                [new, memory, text],
            )
            changes.append(StatusChange(rule=text, old=old, new=new, confirmations=row[1],
                                        contradictions=row[2]))  # fmt: skip
            rule = touched[text]
            if new == "verified":
                self.db.execute(
                    "INSERT OR REPLACE INTO discoveries (memory, rule, sentence, status, "
                    "verified_at, run_id, level, episode, step, llm_calls, confirmations) "
                    "VALUES (?, ?, ?, 'verified', ?, ?, ?, ?, ?, ?, ?)",
                    [memory, text, rule.sentence, now, where.run_id, where.level, where.episode,
                     where.step, where.llm_calls, row[1]],
                )  # fmt: skip
            elif new == "retracted":
                self.db.execute(
                    "UPDATE discoveries SET status = 'retracted', retracted_at = ?, "
                    "retracted_where = ? WHERE memory = ? AND rule = ?",
                    [now, where.where(), memory, text],
                )
        in_model_changed = [
            c for c in changes if (c.old in IN_WORLD_MODEL) != (c.new in IN_WORLD_MODEL)
        ]
        verified = [c for c in changes if c.new == "verified" and c.old == "given"]
        for change in in_model_changed + verified:
            verb = {"verified": "verified", "retracted": "retracted", "refuted": "refuted"}.get(
                change.new, change.new
            )
            kind = "added" if change.new == "verified" else "retracted"
            how = "confirmed" if change.new == "verified" else "contradicted"
            cause = (
                f"{verb} {change.rule}: {how} at {where.where()} "
                f"({change.confirmations} for, {change.contradictions} against)"
            )
            change.version = self._new_version(memory, kind, [change.rule], cause, where, now)
        return changes

    def _insert_rule(self, memory: str, rule: Rule, source: str, now: str, test: str = "") -> bool:
        cur = self.db.execute(
            "INSERT OR IGNORE INTO hypotheses (memory, rule, kind, colour, status, source, test, "
            "proposals, confirmations, contradictions, created_at, updated_at) "
            "VALUES (?, ?, ?, ?, 'hypothesis', ?, ?, 0, 0, 0, ?, ?)",
            [memory, rule.text, rule.kind.value, rule.colour, source, test, now, now],
        )
        return cur.rowcount > 0

    def _new_version(
        self,
        memory: str,
        change: str,
        rules_changed: list[str],
        cause: str,
        where: Provenance,
        now: str,
    ) -> int:
        from .rules import render_text

        row = self.db.execute(
            "SELECT coalesce(max(version), 0) FROM versions WHERE memory = ?", [memory]
        ).fetchone()
        version = int(row[0]) + 1
        rules = self._rules_in_model(memory)
        last = self.db.execute("SELECT coalesce(max(id), 0) FROM evidence").fetchone()[0]
        self.db.execute(
            "INSERT INTO versions (memory, version, created_at, change, rules_changed, cause, "
            "run_id, level, episode, step, evidence_id, world_model, rules) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [memory, version, now, change, json.dumps(rules_changed), cause, where.run_id,
             where.level, where.episode, where.step, int(last), render_text(rules),
             json.dumps([r.text for r in rules])],
        )  # fmt: skip
        return version

    def _rules_in_model(self, memory: str) -> list[Rule]:
        marks = ", ".join("?" for _ in IN_WORLD_MODEL)
        rows = self.db.execute(
            f"SELECT rule FROM hypotheses WHERE memory = ? AND status IN ({marks})",
            [memory, *IN_WORLD_MODEL],
        ).fetchall()
        return sort_rules([parse_rule(r[0]) for r in rows])

    def propose(
        self, memory: str, rule: Rule, source: str, test: str, where: Provenance
    ) -> RuleRecord:
        """Add ``rule`` as a hypothesis if the memory lacks it and count the proposal. The status
        of a rule the memory already holds is left alone."""

        def run() -> None:
            now = _now()
            self._ensure(memory)
            self._insert_rule(memory, rule, source, now, test)
            self.db.execute(
                "UPDATE hypotheses SET proposals = proposals + 1, updated_at = ?, "
                "test = CASE WHEN ? != '' THEN ? ELSE test END WHERE memory = ? AND rule = ?",
                [now, test, test, memory, rule.text],
            )

        self._write(run)
        record = self.rule(memory, rule)
        assert record is not None
        return record

    def forget(self, memory: str, rule: Rule, cause: str = "") -> bool:
        """Remove ``rule`` and its evidence from ``memory``; False if it was not there."""

        def run() -> bool:
            now = _now()
            row = self.db.execute(
                "SELECT status FROM hypotheses WHERE memory = ? AND rule = ?", [memory, rule.text]
            ).fetchone()
            if row is None:
                return False
            for table in ("hypotheses", "discoveries", "evidence"):
                self.db.execute(
                    f"DELETE FROM {table} WHERE memory = ? AND rule = ?", [memory, rule.text]
                )
            if row[0] in IN_WORLD_MODEL:
                why = cause or f"forgot {rule.text} (was {row[0]})"
                self._new_version(memory, "forgotten", [rule.text], why, Provenance(), now)
            return True

        return self._write(run)

    def put_rules(
        self,
        memory: str,
        rules: list[tuple[Rule, Status, str, str]],
        change: str,
        cause: str,
    ) -> int | None:
        """Add rules with a given status (rule, status, source, test), for import and fork; rules
        the memory already holds are left alone. Returns the new version if the model changed."""

        def run() -> int | None:
            now = _now()
            self._ensure(memory)
            added: list[str] = []
            for rule, status, source, test in rules:
                if self._insert_rule(memory, rule, source, now, test):
                    self.db.execute(
                        "UPDATE hypotheses SET status = ? WHERE memory = ? AND rule = ?",
                        [status, memory, rule.text],
                    )
                    if status in IN_WORLD_MODEL:
                        added.append(rule.text)
            if not added:
                return None
            return self._new_version(memory, change, added, cause, Provenance(), now)

        return self._write(run)

    def copy_discoveries(self, src: str, dst: str, rules: list[str]) -> None:
        """Copy the verification provenance of ``rules`` from ``src`` to ``dst`` (for fork)."""

        def run() -> None:
            for text in rules:
                self.db.execute(
                    "INSERT OR IGNORE INTO discoveries SELECT ?, rule, sentence, status, "
                    "verified_at, run_id, level, episode, step, llm_calls, confirmations, "
                    "retracted_at, retracted_where FROM discoveries WHERE memory = ? AND rule = ?",
                    [dst, src, text],
                )
                self.db.execute(
                    "UPDATE hypotheses SET confirmations = (SELECT confirmations FROM hypotheses "
                    "WHERE memory = ? AND rule = ?) WHERE memory = ? AND rule = ?",
                    [src, text, dst, text],
                )

        self._write(run)

    # ------------------------------------------------------------------ reads
    def held_rules(self, memory: str) -> list[Rule]:
        """Every rule ``memory`` holds, any status (what new evidence is checked against)."""
        rows = self.conn.execute("SELECT rule FROM hypotheses WHERE memory = ?", [memory])
        return [parse_rule(r[0]) for r in rows]

    def rules(self, memory: str, statuses: Iterable[Status] | None = None) -> list[RuleRecord]:
        """The rules of ``memory`` (optionally only some statuses), in world-model order."""
        rows = list(self.db.query("SELECT * FROM hypotheses WHERE memory = ?", [memory]))
        wanted = set(statuses) if statuses is not None else None
        out = [
            RuleRecord(**{k: v for k, v in r.items()}, sentence=parse_rule(r["rule"]).sentence)
            for r in rows
            if wanted is None or r["status"] in wanted
        ]
        return sorted(out, key=lambda r: parse_rule(r.rule).sort_key())

    def rule(self, memory: str, rule: Rule) -> RuleRecord | None:
        rows = list(
            self.db.query(
                "SELECT * FROM hypotheses WHERE memory = ? AND rule = ?", [memory, rule.text]
            )
        )
        if not rows:
            return None
        return RuleRecord(**rows[0], sentence=rule.sentence)

    def discoveries(self, memory: str, include_retracted: bool = True) -> list[DiscoveryRecord]:
        """Rules ever verified in ``memory``, with provenance and current counts."""
        rows = self.db.query(
            "SELECT d.*, coalesce(h.contradictions, 0) AS contradictions FROM discoveries d "
            "LEFT JOIN hypotheses h ON h.memory = d.memory AND h.rule = d.rule "
            "WHERE d.memory = ?",
            [memory],
        )
        out = [DiscoveryRecord(**r) for r in rows]
        if not include_retracted:
            out = [d for d in out if d.status == "verified"]
        return sorted(out, key=lambda d: parse_rule(d.rule).sort_key())

    def evidence(self, memory: str, rule: Rule | None = None) -> list[EvidenceRecord]:
        sql = "SELECT * FROM evidence WHERE memory = ?"
        params: list[Any] = [memory]
        if rule is not None:
            sql += " AND rule = ?"
            params.append(rule.text)
        return [EvidenceRecord(**r) for r in self.db.query(sql + " ORDER BY id", params)]

    def versions(self, memory: str) -> list[VersionRecord]:
        rows = self.db.query("SELECT * FROM versions WHERE memory = ? ORDER BY version", [memory])
        out = []
        for r in rows:
            r["rules_changed"] = json.loads(r["rules_changed"] or "[]")
            r["rules"] = json.loads(r["rules"] or "[]")
            out.append(VersionRecord(**r))
        return out

    def version(self, memory: str, version: int) -> VersionRecord:
        for v in self.versions(memory):
            if v.version == version:
                return v
        known = [v.version for v in self.versions(memory)]
        raise KeyError(
            f"memory {memory!r} has no version {version} (versions: {known or 'none yet'})"
        )

    def model_rules(self, memory: str) -> list[Rule]:
        """The rules of the current world model (verified and given), in order."""
        return self._rules_in_model(memory)
