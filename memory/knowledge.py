"""Predictions from verified rules: what the memory says a walk or a push will do.

:class:`Knowledge` answers the questions a planner over the *believed* world asks: can the agent
walk onto this colour, what happens when it walks into that one, what does pushing an X into a T
do, do doors vanish when a button is covered. Anything no verified rule decides is ``None``
(unknown): a planner treats it as an obstacle, or as something to test.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from .rules import STATE_FREE_KINDS, Rule, RuleKind
from .truth import PushOutcome

_WALK_OUTCOME: dict[RuleKind, str] = {
    RuleKind.GOAL: "goal",
    RuleKind.PASSABLE: "moved",
    RuleKind.BLOCKS: "blocked",
    RuleKind.PICKUP: "picked_up",
    RuleKind.OPENS: "opened",
}
_PUSH_FAMILY = (RuleKind.PUSHABLE, RuleKind.SLIDES, RuleKind.PUSH, RuleKind.PRESS,
                RuleKind.PRESS_ALL, RuleKind.RELEASE)  # fmt: skip


@dataclass
class Knowledge:
    """Lookup tables built from a set of rules taken as true (normally the verified ones)."""

    rules: frozenset[Rule] = frozenset()
    walks: dict[tuple[str, str | None], str] = field(default_factory=dict)
    pushes: dict[tuple[str, str | None, str | None], PushOutcome] = field(default_factory=dict)
    pushable: set[str] = field(default_factory=set)
    press: dict[tuple[str, str], set[str]] = field(default_factory=dict)  # (X, P) -> doors
    press_last: dict[tuple[str, str], set[str]] = field(default_factory=dict)
    release: dict[tuple[str, str], set[str]] = field(default_factory=dict)

    @classmethod
    def of(cls, rules: Iterable[Rule]) -> Knowledge:
        k = cls(rules=frozenset(rules))
        for r in k.rules:
            if r.kind in _WALK_OUTCOME:
                states = (None, "*") if r.kind in STATE_FREE_KINDS else (r.carrying,)
                for s in states:
                    k.walks[(r.colour, s)] = _WALK_OUTCOME[r.kind]
            if r.kind in _PUSH_FAMILY:
                k.pushable.add(r.colour)
            if r.kind is RuleKind.PUSHABLE:
                k.pushes[(r.colour, None, "*")] = PushOutcome(moved=True)
            elif r.kind is RuleKind.SLIDES:
                k.pushes[(r.colour, r.target, "*")] = PushOutcome(moved=True)
            elif r.kind is RuleKind.PUSH:
                k.pushes[(r.colour, r.target, r.carrying)] = PushOutcome(
                    becomes=r.becomes,
                    target_becomes=r.target_becomes,
                    target_disappears=r.target_disappears,
                    loses_key=r.loses_key,
                )
            elif r.kind is RuleKind.PRESS:
                k.press.setdefault((r.colour, r.target or ""), set()).add(r.doors or "")
            elif r.kind is RuleKind.PRESS_ALL:
                k.press_last.setdefault((r.colour, r.target or ""), set()).add(r.doors or "")
            elif r.kind is RuleKind.RELEASE:
                k.release.setdefault((r.colour, r.target or ""), set()).add(r.doors or "")
        return k

    def walk(self, colour: str, carrying: str | None) -> str | None:
        """The outcome of walking into ``colour``: "moved", "goal", "blocked", "picked_up",
        "opened", "push" (a pushable colour) or None (unknown)."""
        if colour in self.pushable:
            return "push"
        found = self.walks.get((colour, "*")) or self.walks.get((colour, carrying))
        return found

    def passable(self, colour: str) -> bool:
        return self.walks.get((colour, "*")) == "moved"

    def push(self, mover: str, target: str | None, carrying: str | None) -> PushOutcome | None:
        """What pushing a ``mover`` into ``target`` (None: empty floor) does, or None."""
        return self.pushes.get((mover, target, "*")) or self.pushes.get((mover, target, carrying))

    def doors_on_press(self, mover: str, target: str, covers_all: bool) -> set[str]:
        """Colours that vanish when ``mover`` is pushed onto ``target``."""
        out = set(self.press.get((mover, target), set()))
        if covers_all:
            out |= self.press_last.get((mover, target), set())
        return out

    def doors_on_release(self, mover: str, target: str) -> set[str]:
        """Vanished colours that come back when ``mover`` leaves ``target``."""
        return set(self.release.get((mover, target), set()))
