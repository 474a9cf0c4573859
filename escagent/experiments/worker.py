"""What a sweep worker process does: build agents, play cells, score the episodes.

A worker sends each finished episode's database row to the main process over its pipe, and the
main process, the database's only writer, inserts it at once (one transaction per row). A single
writer avoids SQLite's lock waits, which made two writing workers slower than one.

An attempt *fails*, instead of giving an episode, when the agent raises, or when one of its LLM
calls ended with an error kind listed in the config's ``failure_kinds`` (default: the backend
failed or timed out, after the backend's own retries). A failure is stored with its kind and
reason; the cell stays open for a resumed sweep. In a curriculum chain a failure stops the chain
(later levels would run with an incomplete memory).
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import signal
import sqlite3
import sys
import time
import traceback
from collections import OrderedDict
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from escagent.agents.memory_place import MemoryPlace
from escagent.types import EpisodeRecord

from .grid import Cell, resolve_options
from .store import cell_row

#: Agent options naming a file the agent keeps its memory in; snapshotted before each curriculum
#: step (and each episode with a memory of its own) so that a rerun starts from the memory the
#: first attempt began with.
MEMORY_FILE_OPTIONS = ("memory_db",)
_AGENT_CACHE_SIZE = 8
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this process when its parent dies (a ``kill -9`` of the sweep must not
    leave workers running); elsewhere fall back to checking the parent pid between episodes."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:
        os._exit(1)


def failure_of(record: EpisodeRecord, failure_kinds: set[str]) -> tuple[str, str] | None:
    """(kind, reason) when an LLM call of the episode ended in one of ``failure_kinds``."""
    for turn in record.turns:
        call = turn.call
        if call is not None and call.error_kind in failure_kinds:
            return str(call.error_kind), f"turn {turn.index}: {call.error or call.error_kind}"
    return None


def call_stats(record: EpisodeRecord) -> dict[str, float]:
    """The episode's LLM calls summed: count, retries, attempts the server turned away, seconds
    waited between attempts (what the driver's router learns from)."""
    calls = [t.call for t in record.turns if t.call is not None]
    return {
        "calls": len(calls),
        "retries": sum(c.retries for c in calls),
        "throttled": sum(c.throttled for c in calls),
        "wait_s": sum(c.wait_s for c in calls),
    }


def with_route(options: dict[str, Any], route: dict[str, str] | None) -> dict[str, Any]:
    """Options with the routed server set as the backend option the model's config names."""
    if not route:
        return options
    backend_options = dict(options.get("backend_options") or {})
    backend_options[route["option"]] = route["url"]
    return {**options, "backend_options": backend_options}


def episode_row(
    cell: Cell, record: EpisodeRecord, attempt: int, worker: int | None = None
) -> dict[str, Any]:
    """The ``episodes`` row of a finished episode: the cell, its metrics and the whole record."""
    from escagent.metrics import episode_metrics, thesis_score

    metrics = episode_metrics(record, level=cell.level)
    memory = record.memory_result
    thesis = thesis_score(cell.level, record.actions)
    if memory is not None and "world_model_prediction" not in record.extra:
        from escagent.memory.predict import prediction_summary

        # the world model as a next-step predictor on random-action traces of this level
        record.extra["world_model_prediction"] = prediction_summary(
            memory.world_model_rules, [cell.level]
        )
    return {
        **cell_row(cell),
        "completed": int(record.completed),
        "interacted": int(metrics.interacted),
        "interaction": json.dumps(metrics.interaction, sort_keys=True),
        "thesis_completed": int(thesis.completed),
        "thesis_interacted": int(thesis.interaction),
        # memory agents (discovery, explorer): the world model against the level's gold rules
        "world_model_precision": memory.world_model_precision if memory else None,
        "world_model_recall": memory.world_model_recall if memory else None,
        "steps": record.steps,
        "llm_calls": record.llm_calls,
        "input_tokens": record.input_tokens,
        "output_tokens": record.output_tokens,
        "seconds": record.seconds,
        "error": record.error,
        "attempt": attempt,
        "worker": worker,
        **{k: v for k, v in call_stats(record).items() if k != "calls"},
        "finished_at": time.time(),
        "record": record.model_dump_json(),
    }


# ----------------------------------------------------------------------------- memory snapshots


def _memory_files(options: dict[str, Any]) -> list[Path]:
    return [Path(str(options[k])) for k in MEMORY_FILE_OPTIONS if options.get(k)]


def _remove_db(path: Path) -> None:
    for suffix in ("", "-wal", "-shm", "-journal"):
        Path(str(path) + suffix).unlink(missing_ok=True)


def owned_memory(options: dict[str, Any]) -> bool:
    """Whether an episode outside a curriculum has memory files of its own (their path names the
    episode's ``{key}`` or ``{chain}``), which a rerun may restore: a memory shared by several
    episodes is never rolled back, since others may have written to it since."""
    return any(
        "{key}" in str(options[k]) or "{chain}" in str(options[k])
        for k in MEMORY_FILE_OPTIONS
        if options.get(k)
    )


def prepare_memory(options: dict[str, Any], position: int) -> None:
    """Before curriculum step ``position`` (or an episode with a memory of its own, position 0):
    restore the memory as it was when this step was first tried (an earlier attempt was killed
    or failed, and may have written part of its episode into it), or snapshot it now, so that
    every attempt starts from exactly the memory the first one started from."""
    for path in _memory_files(options):
        snap = Path(f"{path}.before-{position}")
        absent = Path(f"{snap}.absent")
        if snap.exists() or absent.exists():
            _remove_db(path)
            if snap.exists():
                shutil.copyfile(snap, path)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists():
            tmp = Path(f"{snap}.tmp")
            with sqlite3.connect(str(path)) as src, sqlite3.connect(str(tmp)) as dst:
                src.backup(dst)
            tmp.replace(snap)
        else:
            absent.touch()


# ----------------------------------------------------------------------------- playing cells


class CellRunner:
    """Builds (and caches) agents and plays cells in one process."""

    def __init__(self, run_dir: str, failure_kinds: set[str], worker: int) -> None:
        self.run_dir = run_dir
        self.failure_kinds = failure_kinds
        self.worker = worker
        self._agents: OrderedDict[str, Any] = OrderedDict()

    def agent(self, cell: Cell, options: dict[str, Any]) -> Any:
        from escagent.agents.base import AGENTS, make_agent

        from .config import resolve_factory

        key = json.dumps([cell.agent, options], sort_keys=True, default=str)
        if key in self._agents:
            self._agents.move_to_end(key)
            return self._agents[key]
        if cell.agent in AGENTS:
            agent = make_agent(cell.agent, **options)
        else:  # a "module:Factory" import path
            agent = resolve_factory(cell.agent)(**options)
        self._agents[key] = agent
        while len(self._agents) > _AGENT_CACHE_SIZE:
            self._agents.popitem(last=False)
        return agent

    def play(
        self, cell: Cell, attempt: int, route: dict[str, str] | None = None
    ) -> tuple[str, dict[str, Any]]:
        """Play one cell: ``("done", {"completed", "row", "calls"})`` with the ``episodes`` row to
        store, or ``("failed", {"kind", "reason"})``; on ``route``'s server when given."""
        from escagent.backends import BackendUnavailable

        options = resolve_options(cell.options, self.run_dir, cell.chain, cell.key)
        options = with_route(options, route)
        try:
            if cell.position is not None:
                prepare_memory(options, cell.position)
            elif owned_memory(cell.options):
                prepare_memory(options, 0)  # a memory of its own: a rerun starts from the same
            agent = self.agent(cell, options)
            place = getattr(agent, "place", None)  # a memory agent's MemoryPlace
            if isinstance(place, MemoryPlace):
                place.forget()  # a private memory does not outlive its episode in a sweep
            record = agent.run(cell.level, seed=cell.seed)
        except BackendUnavailable as err:
            return "failed", {"kind": "backend_unavailable", "reason": str(err)}
        except Exception as err:
            tail = "".join(traceback.format_exception(err)[-3:]).strip()
            return "failed", {"kind": "exception", "reason": f"{type(err).__name__}: {err}\n{tail}"}
        calls = call_stats(record)
        failure = failure_of(record, self.failure_kinds)
        if failure is not None:
            tokens = {"input_tokens": record.input_tokens, "output_tokens": record.output_tokens}
            return "failed", {"kind": failure[0], "reason": failure[1], "calls": calls, **tokens}
        row = episode_row(cell, record, attempt, self.worker)
        return "done", {"completed": record.completed, "row": row, "calls": calls}


def redirect_output(log_path: str) -> None:
    """Send this process' stdout and stderr (file descriptors, so C libraries' logs too, such as
    llama.cpp's) to ``log_path``: the sweep's terminal shows only its progress display."""
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


def worker_main(
    worker: int,
    parent_pid: int,
    conn: Connection,
    run_dir: str,
    failure_kinds: list[str],
    log_path: str | None = None,
) -> None:
    """Process entry point: play the units the main process sends over ``conn`` (until ``None``
    or the pipe closes) and report every cell on it; sends are synchronous, so a message sent
    is in the pipe even if this process dies right after."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process handles Ctrl-C
    if log_path:
        redirect_output(log_path)
        print(f"worker {worker} (pid {os.getpid()}) started at {time.ctime()}", flush=True)
    runner = CellRunner(run_dir, set(failure_kinds), worker)
    try:
        while True:
            try:
                item = conn.recv()
            except (EOFError, OSError):
                break  # the main process is gone
            if item is None:
                break
            unit_id, cells, attempts, route = item
            for data in cells:
                cell = Cell.from_json(data)
                conn.send(("begin", unit_id, cell.key, {}))
                status, info = runner.play(cell, attempts.get(cell.key, 1), route)
                conn.send((status, unit_id, cell.key, info))
                if status == "failed":
                    break
            conn.send(("end", unit_id, None, {}))
    finally:
        conn.close()
        sys.stdout.flush()
