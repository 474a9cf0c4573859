"""The actor: executes a compiled chunk of environment actions, stopping at the first surprise.

Every planned step says which event kinds it expects (turning and moving, by default; a push expects
a crate to move). After each step the actor compares the environment's typed events with that
expectation and stops the chunk at the first surprise (blocked, something changed that the plan did
not ask for, the goal reached), so that the planner re-plans on fresh information instead of
executing the rest of a stale plan blind.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from escagent.env import EscGridEnv
from escagent.types import Event, PlannedStep

#: Called with (step number in the episode, the step's events) after every executed action; the
#: discovery agent's verifier hangs here.
StepHook = Callable[[int, list[Event]], None]


@dataclass
class ChunkOutcome:
    """What executing one chunk did."""

    actions: list[int] = field(default_factory=list)
    steps: list[list[Event]] = field(default_factory=list)  # the events of each executed step
    terminated: bool = False
    truncated: bool = False
    stopped_early: str | None = None  # why the chunk stopped before its end

    @property
    def events(self) -> list[Event]:
        return [e for step in self.steps for e in step]

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


def execute(
    env: EscGridEnv,
    steps: Sequence[PlannedStep],
    *,
    max_steps: int,
    on_step: StepHook | None = None,
) -> ChunkOutcome:
    """Run ``steps`` (at most ``max_steps`` of them) and stop at the first surprise."""
    out = ChunkOutcome()
    for i, planned in enumerate(steps):
        if len(out.actions) >= max_steps:
            out.stopped_early = "the step budget ran out"
            break
        _, _, terminated, truncated, info = env.step(planned.action)
        events: list[Event] = info["events"]
        out.actions.append(planned.action)
        out.steps.append(events)
        if on_step is not None:
            on_step(env.step_count, events)
        out.terminated, out.truncated = bool(terminated), bool(truncated)
        if terminated:
            if i + 1 < len(steps):
                out.stopped_early = "the goal was reached"
            break
        if truncated:
            out.stopped_early = "the episode's step limit was reached"
            break
        surprise = [e for e in events if e.kind not in planned.expects]
        if surprise and i + 1 < len(steps):
            out.stopped_early = (
                f"unexpected {', '.join(e.kind for e in surprise)} after step {i + 1}"
            )
            break
    return out


def follow(env: EscGridEnv, obs: Any, policy: Callable[[Any], int]) -> ChunkOutcome:
    """Run a policy that picks every action from the latest observation (``obs``: the one
    ``reset`` returned) until the goal or the episode's step limit: the random and PPO agents."""
    out = ChunkOutcome()
    while not out.done:
        action = int(policy(obs))
        obs, _, terminated, truncated, info = env.step(action)
        out.actions.append(action)
        out.steps.append(info["events"])
        out.terminated, out.truncated = bool(terminated), bool(truncated)
    return out


def play(env: EscGridEnv, actions: Sequence[int]) -> ChunkOutcome:
    """Run a fixed action list without feedback (the single-shot baseline, the oracle's plan)
    until the goal, the episode's step limit or the end of the list."""
    out = ChunkOutcome()
    for action in actions:
        _, _, terminated, truncated, info = env.step(action)
        out.actions.append(action)
        out.steps.append(info["events"])
        out.terminated, out.truncated = bool(terminated), bool(truncated)
        if out.done:
            break
    return out
