"""Sweep throughput: episodes per minute with 1, 2 and 4 worker processes.

Usage: .venv/bin/python benchmarks/sweep.py [--workers 1 2 4] [--scripted-seeds 20]
       [--embedded-seeds 3] [--skip-embedded]

Two grids, each run into a fresh database once per worker count, through the real harness
(:func:`escagent.experiments.run_sweep`: spawned workers, scoring, SQLite writes):

* ``scripted``: the single-shot agent on the scripted backend (one canned reply), the thesis'
  6 levels x SEEDS episodes: the harness' own overhead per episode (prompt building, execution,
  event and thesis-rule scoring, the record in SQLite).
* ``embedded``: the single-shot agent on the embedded Gemma 3 270M (bounded reply: 60 plan
  characters, 12 action codes; one llama.cpp thread per worker), 2 levels x SEEDS episodes.

For each run it prints the wall time, the time until the first episode was stored (worker start-up:
imports, model load) and episodes per minute over the whole run and in the steady state (from the
N-th stored episode on, N = workers, so that every worker has started). The machine is shared and
has 2 cores, so the load average is printed; compare the ratios between worker counts of one run.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from escagent.experiments import parse_config, run_sweep

THESIS_LEVELS = ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"]


def grid(kind: str, seeds: int) -> dict[str, Any]:
    """The benchmark grid of one kind (see the module docstring)."""
    if kind == "scripted":
        model = {
            "label": "script",
            "backend": "scripted",
            "options": {
                "replies": [{"plan": "right", "actionSeq": [0] * 14}],
                "when_exhausted": "repeat",
            },
        }
        levels, options = THESIS_LEVELS, {}
    else:
        model = {"label": "gemma3-270m", "backend": "llamacpp", "options": {"n_threads": 1}}
        levels = ["lvl_1", "lvl_5"]
        options = {"plan_chars": 60, "max_actions": 12, "encoding": "text"}
    return {
        "name": f"bench-{kind}",
        "levels": levels,
        "seeds": {"start": 0, "count": seeds},
        "agents": [{"name": "single-shot", "options": options}],
        "axes": {"models": [model]},
    }


def measure(kind: str, seeds: int, workers: int) -> dict[str, float]:
    """Run the grid once into a fresh database; timings in seconds."""
    config = parse_config(grid(kind, seeds))
    stamps: list[float] = []
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        result = run_sweep(
            config,
            Path(folder) / "bench.sqlite",
            workers,
            on_event=lambda k, cell, info: (
                stamps.append(time.perf_counter()) if k == "done" else None
            ),
        )
        wall = time.perf_counter() - started
    if result.failed or not stamps:
        raise SystemExit(f"{kind} x {workers}: {result.failed} failures: {result.failures[:2]}")
    first = stamps[0] - started
    # steady state: from the moment every worker can have stored its first episode to the end
    k = min(workers, len(stamps) - 1)
    span = stamps[-1] - stamps[k - 1] if k >= 1 else 0.0
    steady = (len(stamps) - k) / span * 60 if span > 0 else 0.0
    return {
        "episodes": float(len(stamps)),
        "wall": wall,
        "first": first,
        "per_minute": len(stamps) / wall * 60,
        "steady_per_minute": steady,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--scripted-seeds", type=int, default=100)
    parser.add_argument("--embedded-seeds", type=int, default=8)
    parser.add_argument("--skip-embedded", action="store_true")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    kinds = [("scripted", args.scripted_seeds)]
    if not args.skip_embedded:
        kinds.append(("embedded", args.embedded_seeds))
    header = f"{'grid':<9} {'workers':>7} {'episodes':>8} {'wall s':>7} {'first s':>7} "
    print(header + f"{'ep/min':>8} {'steady ep/min':>13} {'vs 1 worker':>11}")
    for kind, seeds in kinds:
        base = None
        for workers in args.workers:
            m = measure(kind, seeds, workers)
            base = base or m["steady_per_minute"]
            ratio = m["steady_per_minute"] / base if base else 0.0
            print(
                f"{kind:<9} {workers:>7} {int(m['episodes']):>8} {m['wall']:>7.1f} "
                f"{m['first']:>7.1f} {m['per_minute']:>8.1f} {m['steady_per_minute']:>13.1f} "
                f"{ratio:>10.2f}x",
                flush=True,
            )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
