"""Agents on the shipped generated test sets: completion with 95% Wilson intervals and the median
of steps / proven optimum over solved episodes.

Usage: .venv/bin/python benchmarks/generated_sets.py [--sets test-false_wall,...]
       [--agents oracle,random,explorer,feedback-random-planner] [--seeds 1] [--per-set N]
       [--out out.json] [--records episodes.jsonl]

Agent rows are those of ``benchmarks/agents.py`` (:data:`AGENT_ROWS`); each level
of a set is played with seeds 0..N-1. Every level's optimum is proven (``optimal_steps`` in its
file), so steps/optimal is exact.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from escagent.levels import load_level
from escagent.levels.generated import set_members, shipped_sets

from escagent.metrics.stats import wilson

sys.path.insert(0, str(Path(__file__).resolve().parent))
from agents import AGENT_ROWS, agent_for  # the shared agent rows
from cli_options import add_out, parse  # the CLI's option grammar


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", default=",".join(shipped_sets()))
    parser.add_argument("--agents", default="oracle,random,explorer,feedback-random-planner")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument(
        "--per-set", type=int, default=0, help="first N levels of each set (0: all)"
    )
    add_out(parser)
    parser.add_argument(
        "--records", default="", help="append every episode's record to this JSONL file"
    )
    args = parse(parser)
    sets = [s for s in args.sets.split(",") if s]
    agents = [a for a in args.agents.split(",") if a]
    unknown = [a for a in agents if a not in AGENT_ROWS]
    if unknown:
        parser.error(f"unknown agent rows {unknown}; known: {', '.join(AGENT_ROWS)}")
    out: dict[str, Any] = {}
    print("| set | agent | completion [95% CI] | median steps/optimal | s/episode |")
    print("|---|---|---|---|---|")
    for name in sets:
        refs = set_members(name)[: args.per_set or None]
        for label in agents:
            solved, total, ratios, seconds = 0, 0, [], 0.0
            for ref in refs:
                optimum = load_level(ref).optimal_steps or 0
                for seed in range(args.seeds):
                    started = time.perf_counter()
                    record = agent_for(label).run(ref, seed=seed)
                    seconds += time.perf_counter() - started
                    if args.records:
                        line = {"row": label, **record.model_dump(mode="json")}
                        with open(args.records, "a", encoding="utf-8") as f:
                            f.write(json.dumps(line) + "\n")
                    total += 1
                    if record.completed:
                        solved += 1
                        ratios.append(record.steps / optimum)
            rate = wilson(solved, total)
            median = statistics.median(ratios) if ratios else None
            ratio = f"{median:.2f}" if median is not None else "-"
            print(
                f"| {name} | {label} | {solved}/{total} = {rate.rate:.0%} "
                f"[{rate.low:.0%}, {rate.high:.0%}] | {ratio} | {seconds / total:.2f} |",
                flush=True,
            )
            out.setdefault(name, {})[label] = {
                "solved": solved,
                "episodes": total,
                "low": rate.low,
                "high": rate.high,
                "steps_per_optimal_median": median,
                "seconds": seconds,
            }
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
