"""An agent whose process dies (as a segfault in a native library would) on one level."""

from __future__ import annotations

import os
from typing import Any

from escagent.agents.random_agent import RandomAgent
from escagent.types import EpisodeRecord


class CrashingAgent(RandomAgent):
    """``random``, except that the whole process exits at once on ``crash_level``."""

    name = "crashing"

    def __init__(self, crash_level: str = "lvl_3", max_steps: int | None = 30) -> None:
        super().__init__(max_steps=max_steps)
        self.crash_level = crash_level

    def run(self, level: Any, seed: int | None = None, observer: Any = None) -> EpisodeRecord:
        if str(level) == self.crash_level:
            os._exit(3)
        return super().run(level, seed, observer)
