"""The discovery agent's ``[Safe experiment]`` advice: its per-turn cost, and whether it is enough
to act on.

Usage: .venv/bin/python benchmarks/discovery_advice.py [-l lvl_12 ...] [--layouts] [--out FILE]

Each level is played once (seed 0, an empty private memory, ``--actions choices --chunk 1``) by
two scripted planners through the real discovery loop: ``follow`` picks the menu option the
section names (``escagent.planning.advice.advised_option``; option 1 where it names none), and
``option 1`` always picks option 1 with the advice off (the menu's own ranking, the
"always option 1" row of the README). Neither is an LLM: ``follow`` measures whether the advice
alone carries a planner to the goal, not what a model makes of it. Per row: solved, steps,
turns, and the advisor's wall-clock time per turn (median, 90th percentile, max, in ms) with the
share of turns it searched (the others carried on the plan advised before), and its total
seconds in the episode. ``--layouts`` adds
the hand-made layouts of ``tests/agents/test_discovery_advice.py`` and
``tests/agents/test_explorer_seek.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from cli_options import add_levels, add_out, parse  # the CLI's option grammar

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend
from escagent.planning import advice as advice_module
from escagent.planning.advice import advised_option

DEFAULT_LEVELS = ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")
LLM_CALLS = 300


def _layouts() -> list[Any]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from agents.test_discovery_advice import ABOVE_GAP, EDGE_CRATE
    from agents.test_explorer_seek import CRATE_GAP, DISTRACTOR, KEY_POCKET, TWO_BUTTONS

    return [ABOVE_GAP, EDGE_CRATE, CRATE_GAP, KEY_POCKET, DISTRACTOR, TWO_BUTTONS]


def follow_reply(messages: Any, schema: Any) -> dict[str, Any]:
    """A scripted planner's reply that copies the option the turn's ``[Safe experiment]``
    section names (option 1 where it names none)."""
    return {"reasoning": "", "choice": advised_option(messages[-1].content) or 1}


def play(level: Any, planner: str) -> dict[str, Any]:
    """One episode of ``planner`` (``follow`` or ``option 1``) with the advisor timed."""
    times: list[float] = []
    searched: list[bool] = []
    advise = advice_module.Advisor.advise

    def timed(self: Any, snap: Any, rules: Any) -> Any:
        start = time.perf_counter()
        out = advise(self, snap, rules)
        times.append(time.perf_counter() - start)
        searched.append(out.searched)
        return out

    def reply(messages: Any, schema: Any) -> dict[str, Any]:
        if planner == "follow":
            return follow_reply(messages, schema)
        return {"reasoning": "", "choice": 1}

    advice_module.Advisor.advise = timed  # type: ignore[method-assign]
    try:
        agent = make_agent(
            "discovery",
            backend=ScriptedBackend(reply),
            memory_db=":memory:",
            actions="choices",
            chunk=1,
            retries=0,
            llm_calls=LLM_CALLS,
            advice=planner == "follow",
        )
        record = agent.run(level, seed=0)
    finally:
        advice_module.Advisor.advise = advise  # type: ignore[method-assign]
    ms = sorted(t * 1000 for t in times)
    return {
        "level": getattr(level, "name", level),
        "planner": planner,
        "solved": bool(record.completed),
        "steps": record.steps,
        "turns": len(record.turns),
        "advice median ms": statistics.median(ms) if ms else None,
        "advice p90 ms": ms[int(0.9 * (len(ms) - 1))] if ms else None,
        "advice max ms": ms[-1] if ms else None,
        "searched": sum(searched) / len(searched) if searched else None,
        "advice total s": sum(times) if times else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_levels(parser, DEFAULT_LEVELS)
    parser.add_argument("--layouts", action="store_true", help="add the hand-made test layouts")
    add_out(parser, "write the rows here (JSON)")
    args = parse(parser)
    levels: list[Any] = list(args.levels) + (_layouts() if args.layouts else [])
    rows = [play(level, planner) for level in levels for planner in ("follow", "option 1")]
    header = ["level", "planner", "solved", "steps", "turns", "advice median ms",
              "advice p90 ms", "advice max ms", "searched", "advice total s"]  # fmt: skip
    print(" | ".join(header))
    for r in rows:
        cells = [f"{v:.2f}" if isinstance(v, float) else str(v) for v in (r[h] for h in header)]
        print(" | ".join(cells))
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
