"""The memory database's layout: its tables, its version, and the migrations between versions.

:class:`~escagent.memory.store.MemoryStore` checks ``schema_version`` on open: an empty file gets
the current layout; an older one is migrated step by step (:data:`MIGRATIONS`, version N to N + 1);
a newer one is refused with a message to upgrade.
"""

from __future__ import annotations

from collections.abc import Callable

from sqlite_utils import Database

SCHEMA_VERSION = 1

#: Migrations from version N to N + 1 (none yet: version 1 is the first layout).
MIGRATIONS: dict[int, Callable[[Database], None]] = {}


def create_schema(db: Database) -> None:
    """Create every table of layout version :data:`SCHEMA_VERSION` (inside the caller's
    transaction)."""
    db.table("schema_version").create({"version": int}, if_not_exists=True)
    db.table("memories").create(
        {"name": str, "created_at": str, "description": str}, pk="name", if_not_exists=True
    )
    db.table("hypotheses").create(
        {
            "memory": str,
            "rule": str,
            "kind": str,
            "colour": str,
            "status": str,
            "source": str,
            "test": str,
            "proposals": int,
            "confirmations": int,
            "contradictions": int,
            "created_at": str,
            "updated_at": str,
        },
        pk=("memory", "rule"),
        not_null={"status", "kind", "colour"},
        defaults={"proposals": 0, "confirmations": 0, "contradictions": 0, "test": ""},
        if_not_exists=True,
    )
    db.table("discoveries").create(
        {
            "memory": str,
            "rule": str,
            "sentence": str,
            "status": str,
            "verified_at": str,
            "run_id": str,
            "level": str,
            "episode": int,
            "step": int,
            "llm_calls": int,
            "confirmations": int,
            "retracted_at": str,
            "retracted_where": str,
        },
        pk=("memory", "rule"),
        if_not_exists=True,
    )
    db.table("evidence").create(
        {
            "id": int,
            "memory": str,
            "rule": str,
            "sign": int,
            "run_id": str,
            "level": str,
            "episode": int,
            "step": int,
            "llm_calls": int,
            "detail": str,
            "created_at": str,
        },
        pk="id",
        if_not_exists=True,
    )
    db.table("evidence").create_index(["memory", "rule"], if_not_exists=True)
    db.table("versions").create(
        {
            "memory": str,
            "version": int,
            "created_at": str,
            "change": str,
            "rules_changed": str,
            "cause": str,
            "run_id": str,
            "level": str,
            "episode": int,
            "step": int,
            "evidence_id": int,
            "world_model": str,
            "rules": str,
        },
        pk=("memory", "version"),
        if_not_exists=True,
    )
