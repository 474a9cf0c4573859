"""Embedded-model speed: Gemma 3 270M tokens/s, free text versus JSON grammar, 1 and 2 threads.

Usage: .venv/bin/python benchmarks/llm_speed.py [--threads 1 2] [--max-tokens 96] [--repeats 3]

Generation speed = output tokens / seconds of a call whose prompt is already in llama.cpp's KV
cache (a warm-up call with the same prompt comes first), so the figure is decoding speed, not
prompt evaluation. Repeats are interleaved across the configurations so that a noisy neighbour on
this shared machine hits all of them alike; the best repeat is reported. Ratios to "free text, 1
thread" are the numbers to compare across machines. The load average at the start is printed
because thread contention dominates: with cores busy, 2 threads can be far slower than 1.

Other timings (e.g. seconds per single-shot episode) can reuse :func:`measure` with any backend
and prompt, and add their rows to the table printed by :func:`print_rows`.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

from pydantic import BaseModel, Field

from escagent.backends import CallOptions, ChatMessage
from escagent.backends.base import Backend
from escagent.backends.llamacpp import LlamaCppBackend, free_cores

PROMPT = [
    ChatMessage(role="system", content="You are a planner for a robot in a grid world."),
    ChatMessage(
        role="user",
        content=(
            "The robot stands at (1, 1) facing right; the goal is at (19, 10). Walls surround the "
            "room. Describe a plan in detail, then list the moves as codes "
            "(0 RIGHT, 1 DOWN, 2 LEFT, 3 UP)."
        ),
    ),
]


class PlanReply(BaseModel):
    """The thesis' response shape, bounded so that the grammar cannot run forever."""

    plan: str = Field(max_length=300)
    actionSeq: list[int] = Field(max_length=40)


@dataclass(frozen=True)
class Row:
    label: str
    output_tokens: int
    seconds: float

    @property
    def tokens_per_s(self) -> float:
        return self.output_tokens / self.seconds if self.seconds > 0 else 0.0


def measure(
    backend: Backend,
    messages: list[ChatMessage],
    schema: type[BaseModel] | None,
    options: CallOptions,
) -> tuple[int, float]:
    """One call: (output tokens, wall seconds). Failures still count the tokens they produced."""
    started = time.perf_counter()
    reply = backend.complete(messages, schema, options)
    return reply.record.output_tokens, time.perf_counter() - started


def token_speed_rows(threads: list[int], max_tokens: int, repeats: int) -> list[Row]:
    """Best-of-``repeats`` decoding speed for each (threads, free text / grammar) configuration."""
    options = CallOptions(max_tokens=max_tokens, retries=0, timeout_s=None)
    configs = [
        (f"{'grammar' if schema else 'free text'}, {n} thread{'s' if n > 1 else ''}", n, schema)
        for n in threads
        for schema in (None, PlanReply)
    ]
    backends = {n: LlamaCppBackend(n_threads=n) for n in threads}
    for _label, n, schema in configs:  # load the model(s), fill the prompt cache
        measure(backends[n], PROMPT, schema, options)
    best: dict[str, tuple[int, float]] = {}
    for _ in range(repeats):
        for label, n, schema in configs:
            tokens, seconds = measure(backends[n], PROMPT, schema, options)
            if label not in best or tokens / seconds > best[label][0] / best[label][1]:
                best[label] = (tokens, seconds)
    return [Row(label, *best[label]) for label, _, _ in configs]


def print_rows(rows: list[Row]) -> None:
    base = rows[0].tokens_per_s or 1.0
    print(f"{'configuration':24} {'tokens':>7} {'seconds':>8} {'tokens/s':>9} {'x first':>8}")
    for row in rows:
        print(
            f"{row.label:24} {row.output_tokens:7d} {row.seconds:8.2f} {row.tokens_per_s:9.1f} "
            f"{row.tokens_per_s / base:8.2f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--max-tokens", type=int, default=96)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    load = os.getloadavg()
    print(
        f"cores allowed {len(os.sched_getaffinity(0))}, load average {load[0]:.2f} "
        f"{load[1]:.2f} {load[2]:.2f}, free cores {free_cores()}"
    )
    print_rows(token_speed_rows(args.threads, args.max_tokens, args.repeats))


if __name__ == "__main__":
    main()
