"""Agents per level: the oracle's optimal steps and solve time, then success and steps/optimal of
the other agents over several seeds.

Usage: .venv/bin/python benchmarks/agents.py [--seeds 5] [--first-seed 0] [-l lvl_1 -l lvl_12]
       [--agents random] [--wilson] [--out out.json]

The oracle row is the denominator of every efficiency figure; a plan the oracle could not prove
optimal (lvl_13a, lvl_13b) is marked ``*`` with its proven lower bound, and ratios there are against
that upper bound. Other agents are rows of :data:`AGENT_ROWS` (name -> options for
:func:`escagent.agents.make_agent`); adding the explorer or a feedback configuration is one entry.
``steps/opt`` is the median over solved episodes of steps / oracle steps for the same seed.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import asdict, dataclass, field
from typing import Any

from cli_options import add_levels, add_out, parse  # the CLI's option grammar
from escagent.levels import builtin_names, load_level

from escagent.agents import make_agent
from escagent.metrics.stats import wilson
from escagent.planning.oracle import solve_level

#: Agent rows: label -> (registered agent name, options). Add explorer / feedback rows here.
#: ``oracle`` plays the oracle's plan (the ceiling row beside the floors).
#: The closed-loop rows share one budget (300 environment steps, 6 planner calls), so the embedded
#: model is compared with a random-choice planner in the same loop and with the LLM-free explorer.
_LOOP = {"env_steps": 300, "llm_calls": 6, "chunk": 4, "max_tokens": 96, "retries": 0}
#: The embedded model's calls may take minutes on a loaded machine: 30 min before a timeout.
_GEMMA = {**_LOOP, "backend_options": {"n_threads": 1}, "timeout_s": 1800}
#: ``*-choices`` rows use the ``choices`` menu (a chunk of up to 4 choices per reply); the others
#: the default ``skills`` interface (a chunk of up to 4 skills). Two scripted planners are the
#: yardsticks of a model that does not choose: ``first-choice`` always takes option 1 (the menu's
#: top-ranked option), ``count-choices`` always replies options 1, 2, 3, 4 in that order (what the
#: untrained Gemma 3 270M replies under ``choices``).
_CHOICES = {"actions": "choices"}
#: Scripted planner name -> the choices it always replies.
_SCRIPTED_CHOICES: dict[str, list[int]] = {"first-choice": [1], "count-choices": [1, 2, 3, 4]}


def _scripted_choice_backend(name: str) -> Any:
    from escagent.backends import ScriptedBackend

    picked = _SCRIPTED_CHOICES[name]

    def reply(messages: Any, schema: Any) -> dict[str, Any]:
        return {"reasoning": "", "hypotheses": [], "choices": list(picked)}

    return ScriptedBackend(reply, model=name)


AGENT_ROWS: dict[str, tuple[str, dict[str, Any]]] = {
    "oracle": ("oracle", {}),
    "random": ("random", {}),
    "random-300": ("random", {"max_steps": 300}),
    "explorer": ("explorer", {"memory_db": ":memory:", "max_steps": 300}),
    "feedback-random-planner": ("feedback", {**_LOOP, "backend": "random"}),
    "feedback-random-choices": ("feedback", {**_LOOP, **_CHOICES, "backend": "random"}),
    "feedback-first-choice": ("feedback", {**_LOOP, **_CHOICES, "backend": "first-choice"}),
    "feedback-count-choices": ("feedback", {**_LOOP, **_CHOICES, "backend": "count-choices"}),
    "feedback-gemma": ("feedback", _GEMMA),
    "feedback-gemma-choices": ("feedback", {**_GEMMA, **_CHOICES}),
    "discovery-random-planner": (
        "discovery",
        {**_LOOP, "backend": "random", "memory_db": ":memory:"},
    ),
    "discovery-random-choices": (
        "discovery",
        {**_LOOP, **_CHOICES, "backend": "random", "memory_db": ":memory:"},
    ),
    "discovery-gemma": ("discovery", {**_GEMMA, "memory_db": ":memory:"}),
    "discovery-gemma-choices": ("discovery", {**_GEMMA, **_CHOICES, "memory_db": ":memory:"}),
}


def agent_for(label: str) -> Any:
    """A fresh agent for the row ``label`` of :data:`AGENT_ROWS` (a scripted planner gets its
    backend here: a backend object cannot sit in the options table)."""
    name, options = AGENT_ROWS[label]
    if options.get("backend") in _SCRIPTED_CHOICES:
        options = {**options, "backend": _scripted_choice_backend(options["backend"])}
    return make_agent(name, **options)


@dataclass
class OracleCell:
    steps: int | None
    optimal: bool
    lower_bound: int
    seconds: float


@dataclass
class AgentCell:
    solved: int = 0
    episodes: int = 0
    ratios: list[float] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ratio(self) -> float | None:
        return statistics.median(self.ratios) if self.ratios else None


def oracle_for(level: str, seed: int) -> OracleCell:
    started = time.perf_counter()
    plan = solve_level(level, seed)
    return OracleCell(plan.steps, plan.optimal, plan.lower_bound, time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0, help="seeds start here")
    parser.add_argument(
        "--wilson", action="store_true", help="print solved counts with 95%% Wilson intervals"
    )
    add_levels(parser, builtin_names(), shown="all 28")
    parser.add_argument("--agents", default=",".join(AGENT_ROWS), help="rows of AGENT_ROWS")
    add_out(parser)
    parser.add_argument(
        "--records", default="", help="append every episode's record to this JSONL file"
    )
    args = parse(parser)
    levels = args.levels
    rows = [a for a in args.agents.split(",") if a]
    unknown = [a for a in rows if a not in AGENT_ROWS]
    if unknown:
        parser.error(f"unknown agent rows {unknown}; known: {', '.join(AGENT_ROWS)}")

    solve_level("lvl_1")  # warm up imports and MiniGrid before anything is timed
    out: dict[str, Any] = {}
    header = ["level", "oracle steps", "solve s"] + [f"{a} solved / steps/opt" for a in rows]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for level in levels:
        rand = load_level(level).random_goal is not None
        seeds = list(range(args.first_seed, args.first_seed + args.seeds))
        # the oracle once per distinct goal (non-random levels ignore the seed)
        oracles = {s: oracle_for(level, s) for s in (seeds if rand else seeds[:1])}
        cells: dict[str, AgentCell] = {}
        for label in rows:
            cell = AgentCell()
            for seed in seeds:
                record = agent_for(label).run(level, seed=seed)
                if args.records:
                    with open(args.records, "a", encoding="utf-8") as f:
                        f.write(json.dumps({"row": label, **record.model_dump(mode="json")}) + "\n")
                cell.episodes += 1
                cell.seconds += record.seconds
                optimum = oracles[seed if rand else seeds[0]].steps
                if record.completed:
                    cell.solved += 1
                    if optimum:
                        cell.ratios.append(record.steps / optimum)
            cells[label] = cell
        steps_text = "/".join(str(o.steps) for o in oracles.values())
        if not all(o.optimal for o in oracles.values()):
            steps_text += f"* (>= {min(o.lower_bound for o in oracles.values())})"
        solve_s = max(o.seconds for o in oracles.values())
        line = [level, steps_text, f"{solve_s:.2f}"]
        for label in rows:
            c = cells[label]
            ratio = f"{c.ratio:.1f}" if c.ratio is not None else "-"
            solved = f"{c.solved}/{c.episodes}"
            if args.wilson:
                w = wilson(c.solved, c.episodes)
                solved += f" [{w.low:.0%}, {w.high:.0%}]"
            line.append(f"{solved} / {ratio}")
        print("| " + " | ".join(line) + " |", flush=True)
        out[level] = {
            "oracle": {str(s): asdict(o) for s, o in oracles.items()},
            "agents": {
                label: {**asdict(c), "steps_per_optimal_median": c.ratio}
                for label, c in cells.items()
            },
        }
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
