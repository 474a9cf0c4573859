"""The contract every agent fulfils, and the agent registry.

An agent plays one episode of a level and returns an :class:`~escagent.types.EpisodeRecord`;
every agent (thesis single-shot, feedback loop, discovery, oracle, explorer, random) fills the
same record, so sweeps, reports and the CLI treat them alike. Agents are looked up by name in
:data:`AGENTS` (import paths, imported lazily so that listing agents never loads an LLM SDK).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from escagent.levels import Level
from escagent.types import EpisodeRecord, TurnRecord

#: Called after every turn of an episode (live CLI display, progress bars).
TurnObserver = Callable[[TurnRecord], None]


@runtime_checkable
class Agent(Protocol):
    """Plays one episode: builds the environment for ``level``, resets it with ``seed``."""

    name: str

    def run(
        self,
        level: str | Path | Level,
        seed: int | None = None,
        observer: TurnObserver | None = None,
    ) -> EpisodeRecord: ...


#: name -> "module:factory". A factory takes keyword options and returns an :class:`Agent`.
AGENTS: dict[str, str] = {
    "random": "escagent.agents.random_agent:RandomAgent",
    "oracle": "escagent.agents.oracle:OracleAgent",
    "single-shot": "escagent.agents.single_shot:SingleShotAgent",
    "feedback": "escagent.agents.feedback:FeedbackAgent",
    "discovery": "escagent.agents.discovery:DiscoveryAgent",
    "explorer": "escagent.agents.explorer:ExplorerAgent",
    "ppo": "escagent.rl.agent:PPOAgent",
}


def make_agent(name: str, **options: Any) -> Agent:
    """Build the agent registered under ``name`` with its options."""
    try:
        target = AGENTS[name]
    except KeyError:
        raise ValueError(
            f"unknown agent {name!r}; known agents: {', '.join(sorted(AGENTS))}"
        ) from None
    module_name, _, attr = target.partition(":")
    factory = getattr(importlib.import_module(module_name), attr)
    agent: Agent = factory(**options)
    return agent
