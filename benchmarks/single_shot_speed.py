"""Seconds per single-shot episode on the embedded Gemma 3 270M, one episode per encoding.

Usage: .venv/bin/python benchmarks/single_shot_speed.py [--level lvl_5] [--threads 1]
       [--nlwm none] [--prompt base] [--plan-chars 160] [--max-actions 40] [--repeats 1]

Loads the model once (timed apart, with a one-token warm-up call), then runs the single-shot agent
with its defaults (bounded schema, the thesis prompt) on LEVEL with the ``matrix`` and the ``text``
encoding, interleaved when repeated. Prints per encoding: episode seconds, the share spent in the
model call, input/output tokens and output tokens per second; and the matrix/text ratio. The machine
is shared, so the load average at the start is printed too; compare ratios from one run.
:func:`measure_episode` is importable for other benchmarks.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from escagent.agents.single_shot import DEFAULT_MAX_ACTIONS, DEFAULT_PLAN_CHARS, SingleShotAgent
from escagent.backends import CallOptions, make_backend


def measure_episode(agent: SingleShotAgent, level: str, seed: int = 0) -> dict[str, Any]:
    """Run one episode and return its timing and token counts."""
    record = agent.run(level, seed=seed)
    call = record.turns[0].call
    latency = call.latency_s if call is not None else 0.0
    return {
        "seconds": record.seconds,
        "llm_seconds": latency,
        "input_tokens": record.input_tokens,
        "output_tokens": record.output_tokens,
        "output_tokens_per_s": record.output_tokens / latency if latency > 0 else 0.0,
        "parsed": call is not None and call.error_kind is None,
        "completed": record.completed,
        "steps": record.steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--level", default="lvl_5")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--nlwm", default="none", choices=["none", "gold"])
    parser.add_argument("--prompt", default="base", choices=["base", "cot"])
    parser.add_argument("--plan-chars", type=int, default=DEFAULT_PLAN_CHARS)
    parser.add_argument("--max-actions", type=int, default=DEFAULT_MAX_ACTIONS)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()

    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    backend = make_backend("llamacpp", n_threads=args.threads)
    started = time.perf_counter()
    backend.complete([{"role": "user", "content": "hi"}], options=CallOptions(max_tokens=1))
    print(
        f"model load + 1-token warm-up: {time.perf_counter() - started:.1f} s "
        f"({backend.model}, n_threads={args.threads})"
    )

    results: dict[str, list[dict[str, Any]]] = {"matrix": [], "text": []}
    for i in range(args.repeats):
        for encoding in results:
            agent = SingleShotAgent(
                nlwm=args.nlwm,
                prompt=args.prompt,
                encoding=encoding,  # type: ignore[arg-type]
                backend=backend,
                plan_chars=args.plan_chars,
                max_actions=args.max_actions,
            )
            results[encoding].append(measure_episode(agent, args.level, seed=i))

    print(
        f"\n{args.level}, nlwm {args.nlwm}, prompt {args.prompt}, bounds "
        f"{args.plan_chars} chars / {args.max_actions} actions, {args.repeats} run(s) each"
    )
    print(
        f"{'encoding':9} {'s/episode':>9} {'llm share':>9} {'in tok':>7} {'out tok':>7} "
        f"{'out tok/s':>9} {'parsed':>6}"
    )
    mean: dict[str, float] = {}
    for encoding, runs in results.items():
        n = len(runs)
        seconds = sum(r["seconds"] for r in runs) / n
        mean[encoding] = seconds
        share = sum(r["llm_seconds"] for r in runs) / max(1e-9, sum(r["seconds"] for r in runs))
        print(
            f"{encoding:9} {seconds:9.1f} {share:9.3f} "
            f"{sum(r['input_tokens'] for r in runs) // n:7d} "
            f"{sum(r['output_tokens'] for r in runs) // n:7d} "
            f"{sum(r['output_tokens_per_s'] for r in runs) / n:9.1f} "
            f"{sum(r['parsed'] for r in runs):3d}/{n}"
        )
    print(f"matrix / text seconds: {mean['matrix'] / mean['text']:.2f}")


if __name__ == "__main__":
    main()
