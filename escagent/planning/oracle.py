"""The oracle: a shortest action sequence (0 left, 1 right, 2 forward) over the true dynamics.

Every efficiency figure is divided by the step count this returns, so it must be exactly optimal,
and fast on the crate-heavy levels: :mod:`.search` explains how (a bit-parallel bounded
breadth-first search with an admissible bound; past a budget, beam searches whose plan is flagged
not proven optimal). Every built-in level but lvl_13a and lvl_13b is proven optimal in well under a
second; there the plans (55 and 52 steps) come in a few seconds as upper bounds, and
``prove=True`` settles lvl_13b (52 is optimal) in about half a minute.

:func:`optimal_steps` / :func:`oracle_steps` cache results in memory and on disk (keyed by the
level's content and the drawn goal), so sweeps can ask for every episode.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from escagent.levels import Level, load_level

from .search import DEFAULT_BEAM, DEFAULT_MAX_CONFIGS, Plan, Search
from .simulator import State, World, from_level


# ---------------------------------------------------------------------- public API
def solve(
    world: World,
    state: State,
    *,
    step_limit: int | None = None,
    max_configs: int = DEFAULT_MAX_CONFIGS,
    beam: int = DEFAULT_BEAM,
    prove: bool = False,
) -> Plan:
    """A shortest plan from ``state`` in ``world`` (at most ``step_limit`` steps, default the
    world's ``max_steps``). Check ``plan.optimal``: past ``max_configs`` the plan comes from a beam
    search and is only an upper bound (``plan.lower_bound`` is proven) unless ``prove`` asks for
    the exact search to settle it however long it takes."""
    return Search(world).solve(
        state, step_limit=step_limit, max_configs=max_configs, beam=beam, prove=prove
    )


def solve_level(level: str | Path | Level, seed: int | None = None, **options: Any) -> Plan:
    """A shortest plan for ``level`` reset with ``seed`` (the seed draws a ``*_rand`` goal)."""
    world, state = from_level(level, seed)
    return solve(world, state, **options)


@dataclass(frozen=True)
class OracleSteps:
    """What :func:`oracle_steps` knows about one episode."""

    steps: int | None  # the plan's length (None: no plan)
    optimal: bool  # proven shortest
    lower_bound: int  # no plan is shorter


#: Bump when the search changes what it returns (cached results of older versions are ignored).
ORACLE_VERSION = 3


def _cache_key(level: Level, seed: int | None) -> str:
    """Levels are keyed by content; a seed only matters where it draws the goal. The budget is
    part of the key because plans past it are upper bounds that depend on it."""
    digest = hashlib.sha256(level.to_text().encode()).hexdigest()[:16]
    goal_seed = seed if level.random_goal is not None else None
    return f"v{ORACLE_VERSION}:{digest}:{goal_seed}:{DEFAULT_MAX_CONFIGS}:{DEFAULT_BEAM}"


_MEMORY: dict[str, OracleSteps] = {}


def cache_path() -> Path:
    """Where the oracle keeps its results (``ESCAGENT_ORACLE_CACHE`` overrides)."""
    override = os.environ.get("ESCAGENT_ORACLE_CACHE")
    if override:
        return Path(override)
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("escagent")) / "oracle_steps.json"


def _read_disk(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _parse_entry(value: Any) -> OracleSteps | None:
    if not isinstance(value, dict):
        return None
    steps, optimal, lower = value.get("steps"), value.get("optimal"), value.get("lower_bound")
    if (
        (steps is None or isinstance(steps, int))
        and isinstance(optimal, bool)
        and isinstance(lower, int)
    ):
        return OracleSteps(steps, optimal, lower)
    return None


def oracle_steps(
    level: str | Path | Level,
    seed: int | None = None,
    *,
    disk: bool = True,
    prove: bool = False,
) -> OracleSteps:
    """The oracle's plan length for ``level`` reset with ``seed``, whether it is proven optimal,
    and the proven lower bound; cached in memory and (with ``disk``) in :func:`cache_path`, a small
    JSON file (a broken or unwritable file only costs a recomputation). ``prove`` replaces an
    unproven entry by a proven one (see :func:`solve`); later calls get the proven entry."""
    lvl = level if isinstance(level, Level) else load_level(level)
    if lvl.random_goal is not None and seed is None:
        raise ValueError(
            f"{lvl.name} draws its goal at reset: give the episode's seed to get its optimal steps"
        )
    key = _cache_key(lvl, seed)
    known = _MEMORY.get(key)
    if known is not None and (known.optimal or not prove):
        return known
    path = cache_path() if disk else None
    if path is not None:
        entry = _parse_entry(_read_disk(path).get(key))
        if entry is not None and (entry.optimal or not prove):
            _MEMORY[key] = entry
            return entry
    plan = solve_level(lvl, seed, prove=prove, max_configs=DEFAULT_MAX_CONFIGS, beam=DEFAULT_BEAM)
    entry = OracleSteps(plan.steps, plan.optimal, plan.lower_bound)
    _MEMORY[key] = entry
    if path is not None:
        stored = _read_disk(path)
        stored[key] = {
            "steps": entry.steps,
            "optimal": entry.optimal,
            "lower_bound": entry.lower_bound,
        }
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(stored, sort_keys=True), encoding="utf-8")
            tmp.replace(path)
        except OSError:
            pass
    return entry


def optimal_steps(
    level: str | Path | Level, seed: int | None = None, *, disk: bool = True, prove: bool = False
) -> int | None:
    """The oracle's step count for ``level`` reset with ``seed`` (None: unsolvable), cached.

    This is the shortest plan's length wherever the exact search finishes (every built-in level
    but lvl_13a and lvl_13b); there it is the best plan found, an upper bound: use
    :func:`oracle_steps` to see ``optimal`` and the proven ``lower_bound``.
    """
    return oracle_steps(level, seed, disk=disk, prove=prove).steps


__all__ = [
    "DEFAULT_BEAM",
    "DEFAULT_MAX_CONFIGS",
    "OracleSteps",
    "Plan",
    "Search",
    "cache_path",
    "optimal_steps",
    "oracle_steps",
    "solve",
    "solve_level",
]
