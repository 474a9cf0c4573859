"""The explorer (no LLM) per level: success, steps against the oracle's optimum, and the quality
of the world model it verified (precision and recall against the level's gold rules).

Usage: .venv/bin/python benchmarks/explorer.py [-l lvl_1 -l lvl_3] [--seeds 10]
       [--strategy survey|seek|direct] [--known] [--small 20] [--out out.json]

Two rows per level: ``fresh`` (an empty memory every episode) and ``curriculum`` (one memory
carried along the levels in the order given, each level played once), over seeds 0..N-1 (the
rows give solved/N and medians). ``--known`` adds a third, ``known``: the memory holds the
levels' rules (the survey's curriculum over the levels, same seed, filled it first), and each
level is played once on its own copy of that memory. ``steps/opt`` is the explorer's steps
divided by the oracle's shortest plan for the same seed: the price of finding out the rules by
acting instead of knowing them. ``solved`` carries its 95% Wilson interval; ``prediction`` is
the event-prediction score of the episode's final world model: the share of interaction steps of
two random-action traces of the level that its verified rules predict right
(``memory.predict.prediction_summary``).
``--small N`` adds a ``small`` row: the first N oracle-solvable random 8x7 rooms of the seek
tests (``tests/agents/test_explorer_seek.py``), from an empty memory, seed 0; ``--generated N``
a row per shipped generated test set (``levels/generated/test-*``, first N, seed 0) and one
pooled over every set.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from cli_options import add_levels, add_out, parse  # the CLI's option grammar
from escagent.memory.predict import prediction_summary

from escagent.agents.explorer import ExplorerAgent
from escagent.metrics.stats import wilson
from escagent.planning.oracle import optimal_steps

GENERATED = Path(__file__).resolve().parents[1] / "levels" / "generated"
DEFAULT_LEVELS = ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")


def row(
    mode: str, level: str, record: Any, optimum: int | None, where: Any = None
) -> dict[str, Any]:
    """One episode's line; ``where``: the level itself when ``level`` is only its name."""
    ratio = record.steps / optimum if record.completed and optimum else None
    return {
        "mode": mode,
        "level": level,
        "solved": record.completed,
        "steps": record.steps,
        "optimal": optimum,
        "steps/opt": ratio,
        "tests": len(record.tests or []),
        "precision": record.memory_result.world_model_precision,
        "recall": record.memory_result.world_model_recall,
        "prediction": prediction_summary(record.memory_result.world_model_rules, [where or level])[
            "interaction_accuracy"
        ],
        "seconds": record.seconds,
    }


def summary(mode: str, level: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One line for a level over seeds: solved/N and medians."""
    done = [r for r in rows if r["solved"]]

    def med(key: str, of: list[dict[str, Any]]) -> float | None:
        values = [r[key] for r in of if r[key] is not None]
        return statistics.median(values) if values else None

    return {
        "mode": mode,
        "level": level,
        "solved": _solved(len(done), len(rows)),
        "steps/opt": med("steps/opt", done),
        "tests": med("tests", rows),
        "precision": med("precision", rows),
        "recall": med("recall", rows),
        "prediction": med("prediction", rows),
        "seconds": med("seconds", rows),
        "max seconds": max(r["seconds"] for r in rows),
    }


def _solved(k: int, n: int) -> str:
    rate = wilson(k, n)
    return f"{k}/{n} [{rate.low:.0%}, {rate.high:.0%}]"


def small_levels(n: int) -> list[Any]:
    """The seek tests' random small rooms that the oracle solves (the first ``n``)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from agents.test_explorer_seek import _reset, _small_level, _solvable

    rng = random.Random(7)
    out = []
    for i in range(4 * n):
        level = _small_level(rng, i)
        if _solvable(_reset(level)):
            out.append(level)
        if len(out) == n:
            break
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_levels(parser, DEFAULT_LEVELS)
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--strategy", default="survey", help="survey, seek or direct")
    parser.add_argument(
        "--known", action="store_true", help="also play each level on the survey's filled memory"
    )
    parser.add_argument("--small", type=int, default=0)
    parser.add_argument(
        "--generated", type=int, default=0, help="first N levels of each shipped test set"
    )
    add_out(parser, "write every episode's numbers here (JSON)")
    args = parse(parser)
    levels = args.levels
    raw: list[dict[str, Any]] = []
    lines: list[dict[str, Any]] = []
    started = time.perf_counter()
    for lv in levels:
        rows = []
        for seed in range(args.seeds):
            record = ExplorerAgent(strategy=args.strategy).run(lv, seed=seed)
            rows.append(row("fresh", lv, record, optimal_steps(lv, seed)))
        raw += rows
        lines.append(summary("fresh", lv, rows))
    per_level: dict[str, list[dict[str, Any]]] = {lv: [] for lv in levels}
    for seed in range(args.seeds):
        with tempfile.TemporaryDirectory() as tmp:
            db = Path(tmp) / "curriculum.db"
            for i, lv in enumerate(levels):
                agent = ExplorerAgent(
                    memory_db=db, memory="curriculum", episode=i, strategy=args.strategy
                )
                record = agent.run(lv, seed=seed)
                per_level[lv].append(row("curriculum", lv, record, optimal_steps(lv, seed)))
    for lv in levels:
        raw += per_level[lv]
        lines.append(summary("curriculum", lv, per_level[lv]))
    if args.known:
        known: dict[str, list[dict[str, Any]]] = {lv: [] for lv in levels}
        for seed in range(args.seeds):
            with tempfile.TemporaryDirectory() as tmp:
                filled = Path(tmp) / "filled" / "memory.db"
                filled.parent.mkdir()
                for i, lv in enumerate(levels):
                    ExplorerAgent(memory_db=filled, memory="known", episode=i).run(lv, seed=seed)
                for i, lv in enumerate(levels):
                    copy = Path(tmp) / lv / "memory.db"
                    shutil.copytree(filled.parent, copy.parent)  # with the WAL files
                    agent = ExplorerAgent(
                        memory_db=copy, memory="known", episode=i, strategy=args.strategy
                    )
                    record = agent.run(lv, seed=seed)
                    known[lv].append(row("known", lv, record, optimal_steps(lv, seed)))
        for lv in levels:
            raw += known[lv]
            lines.append(summary("known", lv, known[lv]))
    for mode in ("fresh", "curriculum", "known"):
        ratios = [r["steps/opt"] for r in lines if r["mode"] == mode and r["steps/opt"]]
        if ratios:
            median = statistics.median(ratios)
            print(f"{mode}: median steps/opt over the solved levels {median:.2f}")
    if args.small:
        rows = []
        for level in small_levels(args.small):
            record = ExplorerAgent(strategy=args.strategy).run(level, seed=0)
            rows.append(row("small", level.name, record, optimal_steps(level, 0), level))
        raw += rows
        lines.append(summary("small", f"{len(rows)} rooms", rows))
    if args.generated:
        pooled: list[dict[str, Any]] = []
        for folder in sorted(GENERATED.glob("test-*")):
            rows = []
            for i in range(min(args.generated, len(list(folder.glob("*.level"))))):
                name = f"generated:{folder.name}/{i:03d}"
                record = ExplorerAgent(strategy=args.strategy).run(name, seed=0)
                rows.append(row("generated", name, record, optimal_steps(name, 0)))
            raw += rows
            pooled += rows
            lines.append(summary("generated", folder.name, rows))
        lines.append(summary("generated", "every set", pooled))
    header = ("mode", "level", "solved", "steps/opt", "tests", "precision", "recall", "prediction",
              "seconds", "max seconds")  # fmt: skip
    print(f"strategy {args.strategy}, seeds 0-{args.seeds - 1}")
    print(" | ".join(header))
    for r in lines:
        cells = [f"{v:.2f}" if isinstance(v, float) else str(v) for v in (r[h] for h in header)]
        print(" | ".join(cells))
    print(f"total {time.perf_counter() - started:.1f} s")
    if args.out:
        Path(args.out).write_text(json.dumps(raw, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
