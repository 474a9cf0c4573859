"""The memory source language: how a prompt's world-model slot names a memory.

A world-model condition is ``none``, ``gold`` (the thesis' NLWM), or a discovered/transferred world
model read from a memory, written ``memory:NAME``, ``memory:NAME@VERSION`` or
``memory:DB_PATH::NAME[@VERSION]``. The agents and the thesis prompts read conditions through
this module, so the language lives beside the memory it names (not in the agents above it).
"""

from __future__ import annotations

from typing import Any

#: World-model conditions of the prompt's world-model slot (the thesis' NLWM slot): nothing, the
#: thesis' gold NLWM, or a discovered/transferred one read from a memory, written
#: ``memory:NAME``, ``memory:NAME@VERSION`` or ``memory:DB_PATH::NAME[@VERSION]``.
NLWM_CHOICES = ("none", "gold", "memory:NAME[@VERSION]")
MEMORY_PREFIX = "memory:"


def check_nlwm(nlwm: str) -> str:
    """``nlwm`` if it names a world-model condition, else a ValueError saying what is allowed."""
    if nlwm in ("none", "gold") or (nlwm.startswith(MEMORY_PREFIX) and len(nlwm) > 7):
        return nlwm
    raise ValueError(f"nlwm must be one of {', '.join(NLWM_CHOICES)}, got {nlwm!r}")


def parse_source(spec: str) -> tuple[str, str, str]:
    """``memory:[DB_PATH::]NAME[@VERSION]`` as (db path or "", name, version or "")."""
    body = spec.removeprefix(MEMORY_PREFIX)
    db, _, rest = body.rpartition("::")
    name, _, version = rest.partition("@")
    return db, name, version


def describe_source(spec: str) -> str:
    """Where a ``memory:`` world model condition reads from, for the start of a run; raises
    ``ValueError`` (saying how to name a database) when the spec names none."""
    from .store import chosen_db_path

    db, name, version = parse_source(spec)
    path = chosen_db_path(db or None, f"memory:FILE::{name}")
    at = f" version {version}" if version else ""
    return f"world model: memory {name!r}{at} of {path} (read only)"


def memory_world_model(spec: str) -> list[Any]:
    """The world-model rules a ``memory:`` condition names (verified and given rules now, or the
    rules of a recorded version): the "discovered" and "transferred" NLWM conditions."""
    from .api import Memory
    from .rules import parse_rule
    from .store import MemoryLocationError, MemoryStore, MemoryStoreError, chosen_db_path

    db, name, version = parse_source(spec)
    try:  # read only: a world model condition never creates or changes a memory
        path = chosen_db_path(db or None, f"memory:FILE::{name}")
        store = MemoryStore(path, read_only=True)
    except (MemoryLocationError, MemoryStoreError) as err:
        raise ValueError(f"nlwm {spec!r}: {err}") from None
    if name not in store.memories():
        known = ", ".join(store.memories()) or "none"
        store.close()
        raise ValueError(
            f"nlwm {spec!r}: {store.path} has no memory {name!r} (memories there: {known})"
        )
    memory = Memory(store, name)
    if not version:
        return memory.world_model_rules()
    try:
        return [parse_rule(text) for text in memory.store.version(name, int(version)).rules]
    except (KeyError, ValueError) as err:
        raise ValueError(f"nlwm {spec!r}: {err}") from None


def memory_nlwm_statements(spec: str) -> dict[str, str]:
    """A ``memory:`` world model as the thesis' colour -> statement mapping (its NLWM slot)."""
    statements: dict[str, list[str]] = {}
    for rule in memory_world_model(spec):
        statements.setdefault(rule.colour, []).append(rule.sentence)
    return {colour: " ".join(sentences) for colour, sentences in statements.items()}
