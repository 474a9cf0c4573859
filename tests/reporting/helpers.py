"""Small helpers for the reporter tests: tiny levels from text, played with the real environment."""

from __future__ import annotations

from escagent.env import EscGridEnv
from escagent.levels import parse_level

from escagent.types import Event
from escagent.vocab import DIRECTION_NAMES


def tiny_env(rows: list[str], start: tuple[int, int], direction: str = "right") -> EscGridEnv:
    """An environment for a crafted level (rows of level letters; it must contain a goal)."""
    text = "\n".join(
        ["name: tiny", f"start: {start[0]}, {start[1]}", f"direction: {direction}", "grid:", *rows]
    )
    assert direction in DIRECTION_NAMES
    env = EscGridEnv(parse_level(text + "\n"))
    env.reset(seed=0)
    return env


def play(env: EscGridEnv, actions: list[int] | str) -> list[list[Event]]:
    """Step ``actions`` (ints or a string of L/R/F) and return each step's events."""
    codes = [{"L": 0, "R": 1, "F": 2}[a] for a in actions] if isinstance(actions, str) else actions
    steps = []
    for a in codes:
        _, _, terminated, _, info = env.step(a)
        steps.append(info["events"])
        if terminated:
            break
    return steps
