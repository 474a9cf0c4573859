"""World models as next-step predictors on the generated test sets: the explorer's curriculum
memory after each thesis level, beside the thesis' gold rules, the empty and the complete world
model.

Usage: .venv/bin/python benchmarks/prediction.py [--sets test-false_wall,...] [--traces 2]
       [--steps 300] [--memory-db FILE] [--out out.json]

The explorer plays lvl_1 -> lvl_3 -> lvl_5 -> lvl_9 -> lvl_11 -> lvl_12 with one memory (seed 0);
after each level its world model's rules are scored on random-action traces of every level of
every set (pooled per set): interaction accuracy, with the share of interactions predicted
``unknown`` in brackets.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

from cli_options import add_out, parse  # the CLI's option grammar
from escagent.levels.generated import set_members, shipped_sets
from escagent.memory.predict import pool_scores, random_traces, score_steps

from escagent.agents import make_agent
from escagent.cli.memory_score import THESIS_LEVELS, reference_rules


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", default=",".join(shipped_sets()))
    parser.add_argument("--traces", type=int, default=2)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--memory-db", default="")
    add_out(parser)
    args = parse(parser)
    sets = [s for s in args.sets.split(",") if s]
    traces = {
        name: {ref: random_traces(ref, args.traces, args.steps, 0) for ref in set_members(name)}
        for name in sets
    }
    db = args.memory_db or str(Path(tempfile.mkdtemp()) / "curriculum.sqlite")
    agent = make_agent("explorer", memory_db=db, memory="curriculum")
    columns: list[tuple[str, Any]] = []
    for level in THESIS_LEVELS:
        record = agent.run(level, seed=0)
        columns.append((f"explorer after {level}", list(record.extra["world_model_rules"])))
    columns += [("thesis gold", "thesis-gold"), ("empty", "empty"), ("true", "true")]
    out: dict[str, dict[str, Any]] = {}
    print("| set | " + " | ".join(label for label, _ in columns) + " |")
    print("|---|" + "---|" * len(columns))
    for name in sets:
        cells = []
        for label, rules in columns:
            scores = [
                score_steps(reference_rules(rules, ref) if isinstance(rules, str) else rules, t)
                for ref, t in traces[name].items()
            ]
            pooled = pool_scores(scores)
            out.setdefault(name, {})[label] = pooled.model_dump()
            acc, unk = pooled.interaction_accuracy, pooled.unknown_fraction
            cells.append("-" if acc is None else f"{acc:.0%} ({unk:.0%})")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
