"""What ``escagent view PATH`` can show, found under PATH and opened read-only.

PATH is an episode record (``run --out DIR`` writes ``DIR/record.json``; ``--record FILE`` any JSON
file of an :class:`~escagent.types.EpisodeRecord`), a sweep database (``episodes.sqlite``), a memory
database, or a folder holding any of them (a sweep's run folder holds its database and, for memory
agents, ``memory/*.sqlite``). SQLite files are opened with ``mode=ro`` and ``query_only``: the
viewer never writes, migrates or switches a journal mode, so it may look at a sweep still running.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Files a folder scan considers: SQLite databases by suffix, episode records by name or suffix.
DB_SUFFIXES = (".sqlite", ".sqlite3", ".db")
#: A scan stops after this many candidate files (a mistyped PATH such as ``/`` stays quick).
MAX_SCAN = 5000
#: JSON files larger than this are not sniffed for episode records during a folder scan.
MAX_RECORD_BYTES = 64 * 1024 * 1024
_RECORD_KEYS = frozenset({"level", "agent", "completed", "steps", "actions"})
_SKIP_DIRS = frozenset({".git", ".venv", "node_modules", "__pycache__", "report"})


class ViewerError(ValueError):
    """PATH cannot be shown (missing, not a record or database of escagent, unreadable)."""


def connect_readonly(path: Path) -> sqlite3.Connection:
    """Open ``path`` as SQLite for reading only; a clear :class:`ViewerError` if it is not one."""
    uri = path.resolve().as_uri() + "?mode=ro"
    try:
        conn = sqlite3.connect(uri, uri=True, check_same_thread=False)
        conn.execute("PRAGMA query_only = 1")
        conn.execute("SELECT name FROM sqlite_master LIMIT 1").fetchall()
    except sqlite3.DatabaseError as err:
        raise ViewerError(f"{path}: cannot read it as SQLite ({err})") from None
    conn.row_factory = sqlite3.Row
    return conn


def database_kind(conn: sqlite3.Connection) -> str | None:
    """``"sweep"`` (an ``episodes`` table), ``"memory"`` (``hypotheses`` + ``schema_version``)
    or None for any other SQLite file."""
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if "episodes" in tables:
        return "sweep"
    if {"hypotheses", "schema_version", "versions"} <= tables:
        return "memory"
    return None


@dataclass
class SweepSource:
    """A sweep database (read-only connection)."""

    id: str
    path: Path
    label: str
    conn: sqlite3.Connection


@dataclass
class MemorySource:
    """A memory database (read-only connection)."""

    id: str
    path: Path
    label: str
    conn: sqlite3.Connection


@dataclass
class RecordSource:
    """One episode record file, already parsed."""

    id: str
    path: Path
    label: str
    data: dict[str, Any]


@dataclass
class Sources:
    """Everything found under PATH."""

    root: Path
    sweeps: list[SweepSource] = field(default_factory=list)
    memories: list[MemorySource] = field(default_factory=list)
    records: list[RecordSource] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def empty(self) -> bool:
        return not (self.sweeps or self.memories or self.records)

    def close(self) -> None:
        for source in self.sweeps:
            source.conn.close()
        for memory in self.memories:
            memory.conn.close()


def read_record(path: Path) -> dict[str, Any]:
    """The JSON of an episode record file; :class:`ViewerError` if it is not one."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ViewerError(f"{path}: not a JSON episode record ({err})") from None
    if not isinstance(data, dict) or not set(data) >= _RECORD_KEYS:
        missing = sorted(_RECORD_KEYS - set(data)) if isinstance(data, dict) else []
        raise ViewerError(
            f"{path}: JSON, but not an escagent episode record (missing {', '.join(missing)}); "
            "`escagent run --out DIR` writes one as DIR/record.json"
        )
    return data


def discover(path: str | Path) -> Sources:
    """Find and open what PATH holds; :class:`ViewerError` when there is nothing to show."""
    root = Path(path).expanduser()
    if not root.exists():
        raise ViewerError(
            f"{root}: no such file or folder; give an episode record (run --out DIR), a sweep "
            "run folder or episodes.sqlite, or a memory database"
        )
    found = Sources(root=root.resolve() if root.is_dir() else root.resolve().parent)
    if root.is_file():
        _add_file(found, root.resolve(), strict=True)
        return found
    for candidate in _scan(root.resolve()):
        _add_file(found, candidate, strict=False)
    if found.empty():
        raise ViewerError(
            f"{root}: no episode record, sweep database or memory database in this folder"
            + (f" (skipped: {'; '.join(found.skipped[:5])})" if found.skipped else "")
        )
    return found


def _scan(root: Path) -> list[Path]:
    out: list[Path] = []
    stack = [root]
    while stack and len(out) < MAX_SCAN:
        folder = stack.pop()
        try:
            entries = sorted(folder.iterdir())
        except OSError:
            continue
        for entry in entries:
            if entry.is_symlink():
                continue  # a link could lead outside PATH
            if entry.is_dir():
                if entry.name not in _SKIP_DIRS:
                    stack.append(entry)
            elif entry.suffix in DB_SUFFIXES or entry.suffix == ".json":
                out.append(entry)
    return sorted(out)


def _add_file(found: Sources, path: Path, strict: bool) -> None:
    label = str(path.relative_to(found.root)) if path.is_relative_to(found.root) else path.name
    if path.suffix == ".json":
        if not strict and path.stat().st_size > MAX_RECORD_BYTES:
            return
        try:
            data = read_record(path)
        except ViewerError as err:
            if strict:
                raise
            found.skipped.append(str(err))
            return
        found.records.append(RecordSource(f"r{len(found.records)}", path, label, data))
        return
    try:
        conn = connect_readonly(path)
        kind = database_kind(conn)
    except (ViewerError, sqlite3.DatabaseError) as err:
        if strict:
            raise ViewerError(str(err)) from None
        found.skipped.append(str(err))
        return
    if kind == "sweep":
        found.sweeps.append(SweepSource(f"s{len(found.sweeps)}", path, label, conn))
    elif kind == "memory":
        found.memories.append(MemorySource(f"m{len(found.memories)}", path, label, conn))
    else:
        conn.close()
        message = (
            f"{path}: an SQLite file, but neither a sweep database (no episodes table) nor a "
            "memory database (no hypotheses/versions tables)"
        )
        if strict:
            raise ViewerError(message)
        found.skipped.append(message)
