"""What the closed-loop LLM agents share: lazy backends, world-model conditions and beliefs."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from escagent.backends import DEFAULT_BACKEND, Backend
from escagent.levels import Level
from escagent.memory.sources import (
    MEMORY_PREFIX,
    NLWM_CHOICES,
    check_nlwm,
    memory_nlwm_statements,
    memory_world_model,
)
from escagent.planning.colour_beliefs import BelievedWorld

__all__ = [
    "MEMORY_PREFIX",
    "NLWM_CHOICES",
    "LazyBackend",
    "believed_from_rules",
    "check_nlwm",
    "gold_world_model",
    "memory_nlwm_statements",
    "memory_world_model",
]

# The world-model conditions (``none``, ``gold``, ``memory:[DB::]NAME[@VERSION]``) are the memory
# package's source language (:mod:`escagent.memory.sources`); re-exported here for the agents.


class LazyBackend:
    """Builds the named backend on first use, so configuring an agent loads no model."""

    def __init__(
        self,
        backend: str | Backend = DEFAULT_BACKEND,
        model: str | None = None,
        backend_options: Mapping[str, Any] | None = None,
    ) -> None:
        self._spec = backend
        self._backend: Backend | None = backend if isinstance(backend, Backend) else None
        self.model = model
        self.options = dict(backend_options or {})

    def get(self) -> Backend:
        if self._backend is None:
            from escagent.backends import make_backend

            options = dict(self.options)
            if self.model is not None:
                options["model"] = self.model
            self._backend = make_backend(str(self._spec), **options)
        return self._backend


def gold_world_model(level: str | Level) -> str:
    """The thesis' gold NLWM for a level (a name, or a Level) as sentences, or (for levels the
    thesis gave none: generated ones too) the level's gold rules in escagent's rule vocabulary
    rendered as sentences."""
    from escagent.prompts import load_data

    name = level if isinstance(level, str) else level.name
    statements = load_data("thesis/nlwm_gold.json")["levels"].get(name.removesuffix("_rand"))
    if statements:
        return "\n".join(f"- {text}" for text in statements.values())
    from escagent.memory.gold import gold_text

    return gold_text(level)


def believed_from_rules(rules: Iterable[Any]) -> BelievedWorld:
    """The believed world from world-model rules (memory :class:`Rule` objects): goal and
    passable colours can be walked onto, pickup colours picked up, "opens" colours walked through
    while carrying, "blocks" colours stop the agent, and a colour any push rule is about (as the
    pushed one) moves when walked into."""
    names = ("passable", "goal", "pickup", "opens", "blocks")
    kinds: dict[str, set[str]] = {k: set() for k in names}
    pushable: set[str] = set()
    for rule in rules:
        kind = str(rule.kind)
        if kind == "blocks" and getattr(rule, "carrying", None) is not None:
            continue  # blocked only while carrying: says nothing about an empty-handed walk
        if kind in kinds:
            kinds[kind].add(rule.colour)
        elif kind in PUSH_KINDS:
            pushable.add(rule.colour)
    return BelievedWorld(
        passable=frozenset(kinds["passable"] | kinds["goal"]),
        pickup=frozenset(kinds["pickup"]),
        opens=frozenset(kinds["opens"]),
        blocked=frozenset(kinds["blocks"]),
        pushable=frozenset(pushable),
    )


#: Rule kinds whose colour is the pushed one (:class:`escagent.memory.rules.RuleKind`).
PUSH_KINDS = frozenset({"pushable", "slides", "push", "press", "press_all", "release"})
