"""The explorer re-run on one memory: CPU seconds and wasted test searches per episode.

Usage: .venv/bin/python benchmarks/explorer_reruns.py [-l lvl_9 -l lvl_12] [--runs 5]

Plays each level ``--runs`` times, seed 0, all on one fresh memory database (what
``escagent run --agent explorer --memory-db FILE`` does when run again and again). Per episode:
process CPU seconds, steps, rules verified, and the test searches that spent their whole budget
without finding their test (issue 18: these made re-runs slow down as the memory filled).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

from cli_options import add_levels, parse  # the CLI's option grammar

from escagent.agents.explorer import ExplorerAgent
from escagent.planning import believed, probes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_levels(parser, ["lvl_9", "lvl_12"])
    parser.add_argument("--runs", type=int, default=5)
    args = parse(parser)
    wasted = [0]

    def counted(*a: Any, **kw: Any) -> believed.Found | None:
        stats = believed.SearchStats()
        found = believed.search(*a, **{**kw, "stats": stats})
        wasted[0] += found is None and not stats.exhausted
        return found

    probes.search = counted  # type: ignore[assignment]
    print("| level | run | CPU s | steps | verified | budget-exhausting searches |")
    print("|---|---:|---:|---:|---:|---:|")
    for level in args.levels:
        with tempfile.TemporaryDirectory() as tmp:
            db = Path(tmp) / "memory.sqlite"
            for run in range(1, args.runs + 1):
                wasted[0] = 0
                started = time.process_time()
                record = ExplorerAgent(memory_db=db).run(level, seed=0)
                cpu = time.process_time() - started
                found = len(record.discoveries or [])
                print(f"| {level} | {run} | {cpu:.2f} | {record.steps} | {found} | {wasted[0]} |")


if __name__ == "__main__":
    main()
