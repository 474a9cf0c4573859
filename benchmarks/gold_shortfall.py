"""How far the curated gold rules fall short of predicting every interaction, and why.

Usage: .venv/bin/python benchmarks/gold_shortfall.py [--traces 2] [--steps 300]

Random-action traces (seeds 0..) of every built-in level and every level of the shipped test
sets, scored with each level's curated gold rules and its complete true world model; the steps
the gold leaves unknown are counted by the kind of rule no gold sentence states
(:mod:`escagent.memory.gold_gaps`).
"""

from __future__ import annotations

import argparse
from collections import Counter

from escagent.levels import builtin_names
from escagent.levels.generated import set_members, shipped_sets
from escagent.memory.gold_gaps import OMISSIONS, UNEXPLAINED, gold_shortfall
from escagent.memory.predict import random_traces, score_steps, true_rules


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--traces", type=int, default=2)
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    groups = {"built-in levels": list(builtin_names())}
    groups |= {f"generated:{s}": set_members(s) for s in shipped_sets()}
    print(
        "| levels | interaction steps | curated gold predicts | complete model | "
        + " | ".join(OMISSIONS)
        + f" | {UNEXPLAINED} |"
    )
    print("|---" * (5 + len(OMISSIONS)) + "|")
    total: Counter[str] = Counter()
    for group, levels in groups.items():
        counts: Counter[str] = Counter()
        complete = 0
        for level in levels:
            steps = random_traces(level, args.traces, args.steps, seed=0)
            counts += gold_shortfall(level, steps)
            complete += score_steps(true_rules(level), steps).correct_interaction
        total += counts
        _row(f"{group} ({len(levels)})", counts, complete)
        total["complete"] += complete
    _row("all", total, total["complete"])


def _row(name: str, counts: Counter[str], complete: int) -> None:
    steps = counts["predicted"] + sum(counts[k] for k in (*OMISSIONS, UNEXPLAINED))
    cells = [f"{counts[k]}" for k in (*OMISSIONS, UNEXPLAINED)]
    print(
        f"| {name} | {steps} | {counts['predicted'] / steps:.1%} | {complete / steps:.1%} | "
        + " | ".join(cells)
        + " |"
    )


if __name__ == "__main__":
    main()
