"""The shipped generated levels: frozen test sets under ``levels/generated/<set>/NNN.level``.

A shipped generated level is referred to as ``generated:<set>/<index>``
(``generated:test-crate_button/7`` or ``/007``) wherever a level is accepted; ``generated:<set>``
names a whole set where a list of levels is accepted (sweep configs, ``escagent rl train
--levels``, ``escagent memory score``), and :func:`expand_levels` turns it into its members. Each
set's ``manifest.json`` records the generator command that made it (see
:mod:`escagent.levels.generate`). A level the generator draws on demand (``EscGrid-Gen-v0``) is
``generated:<mechanics>@<WxH>/<seed>`` (:mod:`.drawn`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from escagent.importpath import import_object

from .loader import BUILTIN_DIR, GENERATED_PREFIX, SUFFIX, Level, LevelError, parse_level

GENERATED_DIR = BUILTIN_DIR / "generated"
MANIFEST = "manifest.json"


def shipped_sets() -> list[str]:
    """Names of the shipped generated sets (folders of ``levels/generated``), sorted."""
    if not GENERATED_DIR.is_dir():
        return []
    return sorted(p.name for p in GENERATED_DIR.iterdir() if p.is_dir() and any(p.glob("*.level")))


def set_members(name: str) -> list[str]:
    """The references (``generated:<set>/<index>``) of every level of a shipped set, in order."""
    folder = _set_folder(name, f"{GENERATED_PREFIX}{name}")
    return [f"{GENERATED_PREFIX}{name}/{p.stem}" for p in sorted(folder.glob(f"*{SUFFIX}"))]


def manifest(name: str) -> dict[str, Any]:
    """A shipped set's manifest (the generator command and what it produced)."""
    folder = _set_folder(name, f"{GENERATED_PREFIX}{name}")
    data: dict[str, Any] = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    return data


def is_set_reference(ref: str) -> bool:
    """Whether ``ref`` names a whole shipped set (``generated:<set>``)."""
    return ref.startswith(GENERATED_PREFIX) and "/" not in ref.removeprefix(GENERATED_PREFIX)


def expand_levels(refs: list[str] | tuple[str, ...]) -> list[str]:
    """Level references with every set reference (``generated:<set>``) replaced by its members."""
    out: list[str] = []
    for ref in refs:
        out.extend(
            set_members(ref.removeprefix(GENERATED_PREFIX)) if is_set_reference(ref) else [ref]
        )
    return out


def _set_folder(name: str, ref: str) -> Path:
    if "@" in name:
        raise LevelError(
            ref,
            [
                f"{ref!r} names a generator distribution, not a shipped set: a list of levels "
                f"takes its draws one by one ('{GENERATED_PREFIX}{name}/<seed>'), and "
                "`escagent rl train --levels` and EscGrid-Gen-v0 draw from it"
            ],
        )
    folder = GENERATED_DIR / name
    if not name or "/" in name or name.startswith(".") or not folder.is_dir():
        sets = shipped_sets()
        raise LevelError(
            ref,
            [
                f"{ref!r}: no shipped generated set {name!r}; shipped sets: "
                + (", ".join(sets) if sets else "none")
            ],
        )
    return folder


#: Where generator draws are made, as ``module:function`` imported on first use. The generator
#: (layer 6 of docs/CONTRIBUTING.md) runs the oracle, which loads levels through this module, so
#: this layer names it instead of importing it (the inversion of Gymnasium's ``entry_point``).
DRAW_LOADER = "escagent.levels.drawn:load_drawn"


def load_generated(ref: str) -> Level:
    """Load ``generated:<set>/<index>`` (the index with or without leading zeros), or a generator
    draw ``generated:<mechanics>@<WxH>/<seed>`` (see :mod:`.drawn`)."""
    body = ref.removeprefix(GENERATED_PREFIX)
    if "@" in body:
        load_drawn: Callable[[str], Level] = import_object(DRAW_LOADER)
        return load_drawn(ref)
    name, sep, index = body.partition("/")
    folder = _set_folder(name, ref)
    if not sep:
        raise LevelError(
            ref,
            [
                f"{ref!r} names the whole set of {len(set_members(name))} levels; one level is "
                f"'{GENERATED_PREFIX}{name}/<index>' (e.g. {set_members(name)[0]})"
            ],
        )
    path = folder / f"{index}{SUFFIX}"
    if index.isdigit() and not path.exists():
        path = folder / f"{int(index):03d}{SUFFIX}"
    if not path.exists():
        stems = sorted(p.stem for p in folder.glob(f"*{SUFFIX}"))
        raise LevelError(
            ref,
            [f"{ref!r}: set {name!r} has no level {index!r}; it has {stems[0]}..{stems[-1]}"],
        )
    return parse_level(path.read_text(encoding="utf-8"), source=str(path))


__all__ = [
    "GENERATED_DIR",
    "expand_levels",
    "is_set_reference",
    "load_generated",
    "manifest",
    "set_members",
    "shipped_sets",
]
