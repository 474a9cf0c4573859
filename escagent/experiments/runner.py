"""Running a sweep: the grid's open cells on an engine, resumable at any moment.

:func:`plan` compares the grid with the database: which cells are done, which are still open,
which have failed ``max_attempts`` times and are given up. :func:`run_sweep` hands the open units
to an engine (:data:`ENGINES`: ``local``, N ``spawn`` worker processes, see
:mod:`.local_engine`; ``ray``, one Ray task per episode, see :mod:`.ray_engine`) through a
:class:`~.dispatch.Dispatcher` (server routing, cost limit), stores what comes back and reports
every status message to an ``on_event`` callback (the CLI draws the progress bar from it).

Why it is safe to kill: every episode row is committed (by the main process, the only writer) the
moment its worker reports it, with ``INSERT OR IGNORE`` on the cell key, one transaction per row;
the plan of a re-run is computed from what is committed. An episode that was running, or finished
but not yet committed, when the sweep died is simply run again. Workers die with the main
process (``PR_SET_PDEATHSIG``), so a ``kill -9`` leaves none behind. Ctrl-C stops the workers and
returns an interrupted result. The workers' own output (llama.cpp's log lines, prints) goes to
``<db>.workers.log`` beside the database, so the terminal shows only the progress display.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from escagent.importpath import import_object

from .config import ExperimentConfig
from .dispatch import CostGuard, Dispatcher, Job, episode_cost, prices
from .grid import Cell, expand, units
from .lock import sweep_lock
from .routing import Router
from .store import EpisodeStore

#: on_event(kind, cell or None, info): kind is "start" (info: where), "begin", "done", "failed",
#: "worker_died", "moved" (a cell taken back from a server that went down), "server_down",
#: "server_up" (info: model, url, reason).
EventCallback = Callable[[str, Cell | None, dict[str, Any]], None]
#: Engine name -> "module:Class" (imported only when used: Ray is an optional extra).
ENGINES: dict[str, str] = {
    "local": "escagent.experiments.local_engine:LocalEngine",
    "ray": "escagent.experiments.ray_engine:RayEngine",
}


class EngineUnavailable(RuntimeError):
    """An engine cannot run here (its package is missing, its cluster cannot be reached); the
    message says what to install or start."""


class Engine(Protocol):
    """Runs jobs: takes them from the dispatcher while it has room and yields every message
    (kind, job, cell key, info); kinds "begin", "done" (info: completed, row, calls), "failed"
    (info: kind, reason), "worker_died" (info: reason) and "end" (the job's unit is over)."""

    where: str

    def run(self, dispatcher: Dispatcher) -> Iterator[tuple[str, Job, str | None, dict[str, Any]]]:
        """Yield messages until the dispatcher is exhausted and no job is running."""
        ...

    def stop(self) -> None:
        """Stop every worker (idempotent)."""
        ...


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
    stopped: str | None = None  # why it stopped handing out episodes (the cost limit)
    seconds: float = 0.0
    failures: list[tuple[str, str, str]] = field(default_factory=list)  # (cell, kind, reason)
    moved: int = 0  # episodes taken back from a server that went down and run elsewhere
    servers: list[dict[str, Any]] = field(default_factory=list)  # per server, see Router.summary
    spent: float | None = None  # cost of the experiment so far (models with a price)


def make_engine(
    name: str, config: ExperimentConfig, db_path: Path, workers: int, address: str | None = None
) -> Engine:
    """The engine registered as ``name`` (``ValueError`` lists the known ones)."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    factory = import_object(ENGINES[name])
    engine: Engine = factory(config=config, db_path=db_path, workers=workers, address=address)
    return engine


def worker_log(db_path: Path) -> Path:
    """Where the workers' own output goes (C-library logs, prints): beside the database."""
    return db_path.with_name(db_path.stem + ".workers.log")


def default_db(config: ExperimentConfig) -> Path:
    """Where a sweep's database goes unless ``sweep --out`` says otherwise."""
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
    engine: str = "local",
    address: str | None = None,
    cost_limit: float | None = None,
) -> SweepResult:
    """Run the open cells of ``config`` into the database at ``db_path`` on ``engine``
    (``workers``: local worker processes, or at most that many Ray tasks at once; ``address``:
    the Ray cluster). ``cost_limit`` stops handing out episodes before the experiment's cost
    would pass it (see :class:`~.dispatch.CostGuard`). Raises
    :class:`~escagent.experiments.lock.SweepLocked` while another sweep runs on the database."""
    db_path = Path(db_path)
    with sweep_lock(db_path):
        return _run_locked(
            config, db_path, workers, on_event, retry_failed, source, engine, address, cost_limit
        )


def _run_locked(
    config: ExperimentConfig,
    db_path: Path,
    workers: int,
    on_event: EventCallback | None,
    retry_failed: bool,
    source: str,
    engine: str,
    address: str | None,
    cost_limit: float | None,
) -> SweepResult:
    started = time.perf_counter()
    store = EpisodeStore(db_path)
    try:
        the_plan = plan(config, store, retry_failed)
        store.register(config.name, config.model_dump(mode="json"), source, the_plan.cells)
        spent, dearest = store.spent(config.name)
    finally:
        store.close()
    table = prices(config)
    result = SweepResult(spent=spent if table else None)
    todo = the_plan.open_units
    if not todo:
        return result
    emit = on_event or (lambda kind, cell, info: None)
    by_key = {c.key: c for u in todo for c in u}
    attempts = {k: the_plan.failures.get(k, 0) + 1 for k in by_key}
    guard = CostGuard(cost_limit, spent, dearest)
    dispatcher = Dispatcher(todo, attempts, Router.from_config(config), guard)
    size = min(workers, len(todo)) if workers > 0 else 0  # 0: the Ray cluster's CPUs
    runner = make_engine(engine, config, db_path, size, address)
    store = EpisodeStore(db_path)
    last: dict[int, tuple[str, dict[str, Any]]] = {}
    try:
        emit("start", None, {"where": runner.where})
        for kind, job, key, info in runner.run(dispatcher):
            cell = by_key.get(key) if key else None
            if kind == "end":
                done_kind, done_info = last.pop(job.id, ("", {}))
                dispatcher.finish(job, done_kind or None, done_info)
                for event in dispatcher.drain_events():
                    emit(event.kind, None, vars(event))
                if dispatcher.aborted:
                    result.aborted = dispatcher.aborted
                    break
                continue
            if kind in ("done", "failed", "worker_died"):
                dispatcher.note_calls(job, info)
                last[job.id] = (kind, info)
            if kind == "done" and cell is not None:
                row = info.pop("row")
                cost = episode_cost(cell, table, row["input_tokens"], row["output_tokens"])
                row.update(cost=cost, server=job.route.url if job.route else None)
                info["inserted"] = store.add_episode(row)
                info["cost"] = cost
                guard.add(cost)
                job.index += 1
                result.finished += 1
            elif kind == "failed" and cell is not None:
                if info.get("kind") == "backend_unavailable" and job.route is not None:
                    result.moved += 1  # not an attempt: the cell goes to another server
                    emit("moved", cell, {**info, "server": job.route.url})
                    continue
                cost = episode_cost(
                    cell, table, info.get("input_tokens", 0), info.get("output_tokens", 0)
                )
                guard.add(cost)
                info["attempt"] = store.add_failure(cell, info["kind"], info["reason"], cost)
                job.index += 1
            elif kind == "worker_died" and cell is not None:
                info.setdefault("kind", "worker_died")
                store.add_failure(cell, "worker_died", info["reason"])
            if kind in ("failed", "worker_died"):
                result.failed += 1
                result.failures.append(
                    (cell.describe() if cell else "?", info.get("kind", kind), info["reason"])
                )
                if info.get("kind") == "backend_unavailable":
                    result.aborted = info["reason"]
                    emit(kind, cell, info)
                    break
            emit(kind, cell, info)
        if not result.aborted and dispatcher.pending and guard.stopped:
            result.stopped = guard.stopped
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        runner.stop()
        store.close()
        result.servers = dispatcher.router.summary()
        if table:
            result.spent = guard.spent
        result.seconds = time.perf_counter() - started
    return result
