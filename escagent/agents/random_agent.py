"""``random``: uniform random actions, the floor under every other agent."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from escagent.actor import follow
from escagent.env import make
from escagent.levels import Level
from escagent.types import EpisodeRecord

from .base import TurnObserver


class RandomAgent:
    """Picks left / right / forward uniformly at random until the goal or ``max_steps``."""

    name = "random"

    def __init__(self, max_steps: int | None = None) -> None:
        self.max_steps = max_steps

    def run(
        self,
        level: str | Path | Level,
        seed: int | None = None,
        observer: TurnObserver | None = None,
    ) -> EpisodeRecord:
        started = time.perf_counter()
        env = make(level, max_steps=self.max_steps)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        outcome = follow(env, obs, lambda _obs: int(rng.integers(3)))
        return EpisodeRecord(
            level=env.level.name,
            agent=self.name,
            seed=seed,
            completed=outcome.terminated,
            steps=len(outcome.actions),
            actions=outcome.actions,
            seconds=time.perf_counter() - started,
            budgets={"max_steps": env.max_steps},
        )
