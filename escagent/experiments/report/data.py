"""Reading sweep databases into plain rows for the report, and the oracle's optimal step counts."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from escagent.types import EpisodeRecord

from ..grid import CONDITIONS
from ..store import EpisodeStore, StoreError

#: The report's groupings: name -> (row attribute, heading).
AXES: dict[str, tuple[str, str]] = {
    "level": ("level", "level"),
    "world_model": ("world_model", "world model (NLWM)"),
    "action_interface": ("action_interface", "action interface"),
    "encoding": ("encoding", "encoding"),
    "prompt": ("prompt", "prompt"),
    "model": ("model", "model"),
    "agent": ("label", "agent"),
}


@dataclass
class Episode:
    """One stored episode as the report needs it."""

    key: str
    experiment: str
    agent: str
    label: str
    level: str
    seed: int
    position: int | None
    model: str | None
    backend: str | None
    prompt: str | None
    encoding: str | None
    world_model: str | None
    action_interface: str | None
    completed: bool
    interacted: bool
    thesis_completed: bool
    thesis_interacted: bool
    steps: int
    llm_calls: int
    input_tokens: int
    output_tokens: int
    seconds: float
    record_json: str = field(repr=False, default="")
    optimal: int | None = None
    cost: float | None = None  # models with a price in the config

    @property
    def actions(self) -> list[int]:
        data = json.loads(self.record_json) if self.record_json else {}
        return [int(a) for a in data.get("actions", [])]

    def record(self) -> EpisodeRecord | None:
        """The stored record, typed (None when the row kept none)."""
        return EpisodeRecord.model_validate_json(self.record_json) if self.record_json else None

    @property
    def tokens(self) -> int:
        return self.input_tokens + self.output_tokens

    @property
    def step_ratio(self) -> float | None:
        if not self.completed or not self.optimal:
            return None
        return self.steps / self.optimal

    def value(self, axis: str) -> Any:
        return getattr(self, AXES[axis][0])

    def condition(self) -> str:
        """``agent / model / prompt / encoding / world model`` (what applies), for media names."""
        parts = [self.label] + [
            str(getattr(self, c)) for c in CONDITIONS if c != "backend" and getattr(self, c)
        ]
        return " / ".join(parts)


def database_files(source: str | Path) -> list[Path]:
    """The sweep databases a report reads: the file itself, or every ``*.sqlite`` under a folder
    (recursively, report folders excluded)."""
    path = Path(source)
    if path.is_file():
        return [path]
    if path.is_dir():
        found = sorted(p for p in path.rglob("*.sqlite") if _is_sweep_db(p))
        if found:
            return found
        raise StoreError(f"{path}: no sweep database (*.sqlite with an episodes table) in it")
    raise StoreError(f"{path}: no such file or folder")


def _is_sweep_db(path: Path) -> bool:
    try:
        store = EpisodeStore(path, create=False)
    except StoreError:
        return False
    store.close()
    return True


def load_episodes(source: str | Path, experiment: str | None = None) -> list[Episode]:
    """Every stored episode of the database(s) at ``source`` (one experiment if named)."""
    episodes: list[Episode] = []
    for path in database_files(source):
        store = EpisodeStore(path, create=False)
        try:
            for row in store.episodes(experiment):
                episodes.append(episode_from_row(row))
        finally:
            store.close()
    return episodes


def episode_from_row(row: Mapping[str, Any]) -> Episode:
    """An :class:`Episode` from an ``episodes`` row (any mapping of its columns)."""
    return Episode(
        key=row["key"],
        experiment=row["experiment"],
        agent=row["agent"],
        label=row["label"],
        level=row["level"],
        seed=int(row["seed"]),
        position=row["position"],
        model=row["model"],
        backend=row["backend"],
        prompt=row["prompt"],
        encoding=row["encoding"],
        world_model=row["world_model"],
        action_interface=row.get(
            "action_interface"
        ),  # absent from databases written before the axis existed
        completed=bool(row["completed"]),
        interacted=bool(row["interacted"]),
        thesis_completed=bool(row["thesis_completed"]),
        thesis_interacted=bool(row["thesis_interacted"]),
        steps=int(row["steps"] or 0),
        llm_calls=int(row["llm_calls"] or 0),
        input_tokens=int(row["input_tokens"] or 0),
        output_tokens=int(row["output_tokens"] or 0),
        seconds=float(row["seconds"] or 0.0),
        record_json=row["record"] or "",
        cost=float(row["cost"]) if row.get("cost") is not None else None,
    )


# ----------------------------------------------------------------------------- optimal steps


def optimal_steps_function() -> Callable[[str, int], int | None] | None:
    """The oracle's ``optimal_steps(level, seed)`` (None when the planner is not installed)."""
    try:
        from escagent.planning.oracle import optimal_steps
    except ImportError:
        return None
    return optimal_steps


def attach_optimal(
    episodes: Iterable[Episode], progress: Callable[[int, int], None] | None = None
) -> str | None:
    """Fill ``Episode.optimal`` for solved episodes; returns a note when it cannot.
    ``progress(done, total)`` follows the oracle's plans (one per level, per seed on ``*_rand``
    levels; each can take seconds)."""
    function = optimal_steps_function()
    if function is None:
        return "the oracle planner (escagent.planning.oracle) is not available: no steps/optimal"

    @cache
    def optimal(level: str, seed: int) -> int | None:
        try:
            value = function(level, seed)
        except Exception:
            return None
        return int(value) if value else None

    solved = [e for e in episodes if e.completed]
    keys = {(e.level, _seed_for(e.level, e.seed)) for e in solved}
    planned: set[tuple[str, int]] = set()
    failed: set[str] = set()
    for e in solved:
        key = (e.level, _seed_for(e.level, e.seed))
        e.optimal = optimal(*key)
        if key not in planned:
            planned.add(key)
            if progress is not None:
                progress(len(planned), len(keys))
        if e.optimal is None:
            failed.add(e.level)
    if failed:
        return f"no optimal step count for {', '.join(sorted(failed))}"
    return None


@cache
def _seed_for(level: str, seed: int) -> int:
    """Only ``*_rand`` levels depend on the seed; other levels share one oracle call."""
    from escagent.levels import load_level

    try:
        return seed if load_level(level).random_goal is not None else 0
    except Exception:
        return seed
