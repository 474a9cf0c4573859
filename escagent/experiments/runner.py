"""Running a sweep: the grid's open cells on N worker processes, resumable at any moment.

:func:`plan` compares the grid with the database: which cells are done, which are still open,
which have failed ``max_attempts`` times and are given up. :func:`run_sweep` starts the workers
(``spawn`` processes, see :mod:`.worker`), feeds them the open units and reports every status
message to an ``on_event`` callback (the CLI draws the progress bar from it).

Why it is safe to kill: every episode row is committed by the worker the moment the episode ends,
with ``INSERT OR IGNORE`` on the cell key; the plan of a re-run is computed from what is committed.
An episode that was running when the sweep died is simply run again. Workers die with the main
process (``PR_SET_PDEATHSIG``), so a ``kill -9`` leaves none behind. Ctrl-C stops the workers and
returns an interrupted result. The workers' own output (llama.cpp's log lines, prints) goes to
``<db>.workers.log`` beside the database, so the terminal shows only the progress display.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import ExperimentConfig
from .grid import Cell, expand, units
from .store import EpisodeStore
from .worker import worker_main

#: on_event(kind, cell or None, info): kind is "begin", "done", "failed" or "worker_died".
EventCallback = Callable[[str, Cell | None, dict[str, Any]], None]
_POLL_S = 0.25


@dataclass
class SweepPlan:
    """The grid against the database."""

    cells: list[Cell]
    done: set[str]
    open_units: list[list[Cell]]
    given_up: dict[str, int]  # key -> failed attempts (>= max_attempts, not retried)
    failures: dict[str, int]  # key -> failed attempts so far, for open cells

    @property
    def open_cells(self) -> int:
        return sum(len(u) for u in self.open_units)


@dataclass
class SweepResult:
    """What one :func:`run_sweep` call did."""

    finished: int = 0
    failed: int = 0
    interrupted: bool = False
    aborted: str | None = None  # why the sweep stopped early (backend unavailable)
    seconds: float = 0.0
    failures: list[tuple[str, str, str]] = field(default_factory=list)  # (cell, kind, reason)


def worker_log(db_path: Path) -> Path:
    """Where the workers' own output goes (C-library logs, prints): beside the database."""
    return db_path.with_name(db_path.stem + ".workers.log")


def default_db(config: ExperimentConfig) -> Path:
    """Where a sweep's database goes unless ``--db`` says otherwise."""
    return Path("runs") / config.name / "episodes.sqlite"


def plan(config: ExperimentConfig, store: EpisodeStore, retry_failed: bool = False) -> SweepPlan:
    """What is done and what is left of ``config``'s grid in ``store``."""
    cells = expand(config)
    keys = [c.key for c in cells]
    done = store.done_keys(keys)
    failures = {k: n for k, n in store.failure_counts().items() if k in set(keys)}
    given_up = (
        {} if retry_failed else {k: n for k, n in failures.items() if n >= config.max_attempts}
    )
    open_units: list[list[Cell]] = []
    for unit in units(cells):
        todo = [c for c in unit if c.key not in done]
        if not todo:
            continue
        if unit[0].chain is not None:
            # A chain runs in order; it cannot pass a given-up step.
            stop = next((i for i, c in enumerate(todo) if c.key in given_up), None)
            todo = todo if stop is None else todo[:stop]
        else:
            todo = [c for c in todo if c.key not in given_up]
        if todo:
            open_units.append(todo)
    return SweepPlan(cells, done, open_units, given_up, failures)


def run_sweep(
    config: ExperimentConfig,
    db_path: str | Path,
    workers: int = 1,
    on_event: EventCallback | None = None,
    retry_failed: bool = False,
    source: str = "",
) -> SweepResult:
    """Run the open cells of ``config`` into the database at ``db_path``."""
    started = time.perf_counter()
    db_path = Path(db_path)
    store = EpisodeStore(db_path)
    try:
        the_plan = plan(config, store, retry_failed)
        store.register(config.name, config.model_dump(mode="json"), source, the_plan.cells)
        failures = the_plan.failures
    finally:
        store.close()
    result = SweepResult()
    todo = the_plan.open_units
    if not todo:
        return result
    emit = on_event or (lambda kind, cell, info: None)
    by_key = {c.key: c for u in todo for c in u}
    pool = _Pool(
        config,
        db_path,
        min(max(workers, 1), len(todo)),
        todo,
        {k: failures.get(k, 0) + 1 for k in by_key},
    )
    try:
        for kind, key, info in pool.messages():
            cell = by_key.get(key) if key else None
            if kind == "done":
                result.finished += 1
            elif kind in ("failed", "worker_died"):
                result.failed += 1
                result.failures.append(
                    (cell.describe() if cell else "?", info.get("kind", kind), info["reason"])
                )
                if info.get("kind") == "backend_unavailable":
                    result.aborted = info["reason"]
                    break
            emit(kind, cell, info)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        pool.stop()
        result.seconds = time.perf_counter() - started
    return result


class _Pool:
    """Worker processes over one task queue; respawns a worker that died mid-unit."""

    def __init__(
        self,
        config: ExperimentConfig,
        db_path: Path,
        size: int,
        todo: list[list[Cell]],
        attempts: dict[str, int],
    ) -> None:
        self.ctx = mp.get_context("spawn")
        self.config = config
        self.db_path = db_path
        self.tasks: Any = self.ctx.Queue()
        self.results: Any = self.ctx.Queue()
        self.units = {i: unit for i, unit in enumerate(todo)}
        self.open_units = set(self.units)
        self.current: dict[int, tuple[int, str | None]] = {}  # worker -> (unit, cell key)
        for i, unit in self.units.items():
            self.tasks.put((i, [c.to_json() for c in unit], {c.key: attempts[c.key] for c in unit}))
        self.procs: dict[int, Any] = {}
        self._next_id = 0
        for _ in range(size):
            self.tasks.put(None)
            self._spawn()

    def _spawn(self) -> None:
        worker = self._next_id
        self._next_id += 1
        proc = self.ctx.Process(
            target=worker_main,
            args=(
                worker,
                os.getpid(),
                self.tasks,
                self.results,
                str(self.db_path),
                str(self.db_path.parent.resolve()),
                list(self.config.failure_kinds),
                str(worker_log(self.db_path)),
            ),
            daemon=True,
            name=f"escagent-sweep-{worker}",
        )
        proc.start()
        self.procs[worker] = proc

    def messages(self) -> Any:
        """Yield (kind, cell key, info) until every unit has ended."""
        while self.open_units:
            try:
                kind, worker, unit, key, info = self.results.get(timeout=_POLL_S)
            except queue.Empty:
                yield from self._reap()
                if not self.procs and self.open_units:
                    return  # every worker is gone and nothing can finish the rest
                continue
            if kind == "begin":
                self.current[worker] = (unit, key)
            elif kind == "end":
                self.current.pop(worker, None)
                self.open_units.discard(unit)
            yield kind, key, info

    def _reap(self) -> Any:
        """Notice workers that died; report the cell each was playing and replace it."""
        for worker, proc in list(self.procs.items()):
            if proc.is_alive():
                continue
            proc.join()
            del self.procs[worker]
            unit, key = self.current.pop(worker, (None, None))
            if unit is None:
                continue  # it ended normally (after its sentinel) or never started a unit
            self.open_units.discard(unit)
            reason = f"worker process died (exit code {proc.exitcode}) while playing this episode"
            if key is not None:
                store = EpisodeStore(self.db_path)
                cell = next(c for c in self.units[unit] if c.key == key)
                store.add_failure(cell, "worker_died", reason)
                store.close()
            yield "worker_died", key, {"kind": "worker_died", "reason": reason}
            self._spawn()  # takes over the dead worker's unused sentinel

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.is_alive():
                proc.terminate()
        for proc in self.procs.values():
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        for q in (self.tasks, self.results):
            q.cancel_join_thread()
            q.close()
