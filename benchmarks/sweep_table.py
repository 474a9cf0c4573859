"""A sweep database as a README table: completion with 95% Wilson intervals and the median of
steps / optimum per level (or per generated test set), with what each episode cost.

Usage: .venv/bin/python benchmarks/sweep_table.py runs/gemma-choices-thesis/episodes.sqlite
       [--by level|set] [--out out.json]

Made for the long model rows (``benchmarks/configs/*.yaml``), which run as resumable sweeps
instead of inside ``benchmarks/agents.py``; it reads only finished episodes, so it also reports a
sweep that is still running or was stopped (the ``episodes`` column says how many ran). The
optimum is a generated level's proven ``optimal_steps`` or the oracle's plan for the level and
seed; ``s/call`` and ``in/call`` (prompt tokens) are means over the planner calls of the episodes.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
from pathlib import Path
from typing import Any

from cli_options import add_out, parse  # the CLI's option grammar
from escagent.levels import load_level

from escagent.metrics.stats import wilson
from escagent.planning.oracle import solve_level


def optimum(level: str, seed: int, cache: dict[tuple[str, int], int | None]) -> int | None:
    """The level's proven optimum (generated) or the oracle's plan length for this seed."""
    spec = load_level(level)
    if spec.optimal_steps:
        return spec.optimal_steps
    key = (level, seed if spec.random_goal is not None else 0)
    if key not in cache:
        cache[key] = solve_level(level, seed).steps
    return cache[key]


def group_of(level: str, by: str) -> str:
    """``generated:test-x/007`` -> ``test-x`` when grouping by set; the level otherwise."""
    if by == "set" and level.startswith("generated:"):
        return level.split(":", 1)[1].split("/", 1)[0]
    return level


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db", help="a sweep database (episodes.sqlite)")
    parser.add_argument("--by", choices=("level", "set"), default="level")
    add_out(parser)
    args = parse(parser)
    if not Path(args.db).is_file():
        parser.error(f"no sweep database at {args.db}; pass the episodes.sqlite of a sweep")
    con = sqlite3.connect(f"file:{args.db}?mode=ro", uri=True)
    rows = con.execute(
        "SELECT level, seed, completed, steps, llm_calls, input_tokens, seconds, record "
        "FROM episodes ORDER BY finished_at"
    ).fetchall()
    cache: dict[tuple[str, int], int | None] = {}
    groups: dict[str, dict[str, Any]] = {}
    for level, seed, completed, steps, calls, tokens_in, seconds, record in rows:
        g = groups.setdefault(
            group_of(level, args.by),
            {"solved": 0, "episodes": 0, "ratios": [], "seconds": [], "calls": 0, "tokens": 0},
        )
        g["episodes"] += 1
        g["seconds"].append(seconds)
        g["calls"] += calls
        g["tokens"] += tokens_in
        g.setdefault("latency", 0.0)
        g["latency"] += sum(
            (t.get("call") or {}).get("latency_s", 0.0) for t in json.loads(record)["turns"]
        )
        if completed:
            g["solved"] += 1
            best = optimum(level, seed, cache)
            if best:
                g["ratios"].append(steps / best)
    print("| group | solved [95% CI] | steps/opt | episodes | s/episode | s/call | in/call |")
    print("|---|---|---|---:|---:|---:|---:|")
    out: dict[str, Any] = {}
    order = (lambda n: (len(n), n)) if args.by == "level" else (lambda n: (0, n))
    for name in sorted(groups, key=order):
        g = groups[name]
        w = wilson(g["solved"], g["episodes"])
        ratio = statistics.median(g["ratios"]) if g["ratios"] else None
        per_call = g["latency"] / g["calls"] if g["calls"] else 0.0
        tokens = g["tokens"] / g["calls"] if g["calls"] else 0.0
        print(
            f"| {name} | {g['solved']}/{g['episodes']} [{w.low:.0%}, {w.high:.0%}] | "
            f"{f'{ratio:.1f}' if ratio is not None else '-'} | {g['episodes']} | "
            f"{statistics.median(g['seconds']):.0f} | {per_call:.1f} | {tokens:.0f} |"
        )
        out[name] = {
            "solved": g["solved"],
            "episodes": g["episodes"],
            "low": w.low,
            "high": w.high,
            "steps_per_optimal_median": ratio,
            "seconds_median": statistics.median(g["seconds"]),
            "seconds_per_call": per_call,
            "prompt_tokens_per_call": tokens,
        }
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
