"""The explorer (no LLM) per level: success, steps against the oracle's optimum, and the quality
of the world model it verified (precision and recall against the level's gold rules).

Usage: .venv/bin/python benchmarks/explorer.py [--levels lvl_1,lvl_3] [--seed 0] [--json out.json]

Two rows per level: ``fresh`` (an empty memory every episode) and ``curriculum`` (one memory
carried along the levels in the order given, each level played once). ``steps/opt`` is the
explorer's steps divided by the oracle's shortest plan for the same seed: the price of finding
out the rules by acting instead of knowing them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

from escagent.agents.explorer import ExplorerAgent
from escagent.planning.oracle import optimal_steps

DEFAULT_LEVELS = ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")


def row(mode: str, level: str, record: Any, optimum: int | None) -> dict[str, Any]:
    ratio = record.steps / optimum if record.completed and optimum else None
    return {
        "mode": mode,
        "level": level,
        "solved": record.completed,
        "steps": record.steps,
        "optimal": optimum,
        "steps/opt": ratio,
        "tests": len(record.extra["tests"]),
        "precision": record.extra["world_model_precision"],
        "recall": record.extra["world_model_recall"],
        "seconds": record.seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", default=",".join(DEFAULT_LEVELS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    levels = [lv for lv in args.levels.split(",") if lv]
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    optimum = {lv: optimal_steps(lv, args.seed) for lv in levels}
    for lv in levels:
        rows.append(row("fresh", lv, ExplorerAgent().run(lv, seed=args.seed), optimum[lv]))
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "curriculum.db"
        for i, lv in enumerate(levels):
            agent = ExplorerAgent(memory_db=db, memory="curriculum", episode=i)
            rows.append(row("curriculum", lv, agent.run(lv, seed=args.seed), optimum[lv]))
    header = ("mode", "level", "solved", "steps", "optimal", "steps/opt", "tests", "precision",
              "recall", "seconds")  # fmt: skip
    print(" | ".join(header))
    for r in rows:
        cells = [f"{v:.2f}" if isinstance(v, float) else str(v) for v in (r[h] for h in header)]
        print(" | ".join(cells))
    print(f"total {time.perf_counter() - started:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
