"""Marks for planners: which colours the level shows and which the agent has never touched.

A discovery agent probes "unknown colours": those present in the level that it has not yet walked
into, bumped into, pushed, or pushed something into. :class:`Contacts` collects those interactions
from the typed events, so the answer never depends on parsing report text.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from escagent import types as ev
from escagent import vocab
from escagent.types import Event, Snapshot

from .state import as_snapshot

if TYPE_CHECKING:
    from escagent.env import EscGridEnv

#: How the agent met a colour: walked onto or into it, was stopped by it, pushed it, or pushed
#: something into it.
HOW: tuple[str, ...] = ("entered", "blocked", "pushed", "pushed_into")


def _colour(kind: str | None) -> str | None:
    spec = vocab.BY_KIND.get(kind) if kind else None
    return spec.colour if spec is not None else None


def _blocked(e: ev.Blocked) -> list[tuple[str | None, str]]:
    if e.object in ("crate", "key_crate"):
        return [(e.colour, "pushed"), (e.beyond_colour, "pushed_into")]
    return [(e.colour, "blocked")]


def _key_door(e: ev.KeyDoorOpened) -> list[tuple[str | None, str]]:
    if e.by == "agent":
        return [("cyan", "entered")]
    return [("purple", "pushed"), ("cyan", "pushed_into")]


def _key_crate_made(e: ev.KeyCrateMade) -> list[tuple[str | None, str]]:
    if e.how == "key_absorbed":
        return [("orange", "pushed"), ("yellow", "pushed_into")]
    return [("orange", "pushed")]


_CONTACTS: dict[type[Event], Callable[[Any], list[tuple[str | None, str]]]] = {
    ev.Moved: lambda e: [(e.entered_colour, "entered")],
    ev.Blocked: _blocked,
    ev.CratePushed: lambda e: [(e.colour, "pushed"), (e.covered_colour, "pushed_into")],
    ev.KeyPickedUp: lambda e: [("yellow", "entered")],
    ev.KeyDoorOpened: _key_door,
    ev.KeyCrateMade: _key_crate_made,
    ev.CarriedKeyUsedUp: lambda e: [("purple", "pushed")],
    ev.KeyCrateDuplicated: lambda e: [("purple", "pushed"), ("orange", "pushed_into")],
}


def contacts_of(event: Event) -> list[tuple[str, str]]:
    """The (colour, how) pairs one event shows the agent meeting (see :data:`HOW`)."""
    pairs = _CONTACTS.get(type(event), lambda e: [])(event)
    return [(colour, how) for colour, how in pairs if colour is not None]


def _ordered(colours: Iterable[str]) -> list[str]:
    found = set(colours)
    return [c for c in vocab.COLOURS if c in found]


class Contacts:
    """Every colour the agent has met, and how. Feed it each step's events with :meth:`record`."""

    def __init__(self) -> None:
        self.how: dict[str, set[str]] = {}

    def record(self, events: Iterable[Event | Mapping[str, Any]]) -> None:
        for item in events:
            e = item if isinstance(item, Event) else ev.event_from_dict(dict(item))
            for colour, how in contacts_of(e):
                self.how.setdefault(colour, set()).add(how)

    def touched(self) -> list[str]:
        """Colours met at least once, in :data:`vocab.COLOURS` order."""
        return _ordered(self.how)

    def untouched(self, state: Snapshot | EscGridEnv) -> list[str]:
        """Colours present in ``state`` that were never met: the unknown colours."""
        met = set(self.how)
        return [c for c in colours_present(state) if c not in met]


def colours_present(state: Snapshot | EscGridEnv) -> list[str]:
    """Colours of the level's cells, visible or seen hidden under a crate (vocabulary order)."""
    snap = as_snapshot(state)
    kinds = set(snap.cells.values()) | set(snap.covered.values())
    return _ordered(vocab.BY_KIND[k].colour for k in kinds)


def describe_marks(state: Snapshot | EscGridEnv, contacts: Contacts) -> str:
    """One line for a prompt: colours present, and the ones never touched yet."""
    present = colours_present(state)
    unknown = contacts.untouched(state)
    text = "Colours in the level: " + (", ".join(present) if present else "none") + "."
    if unknown:
        return text + " Not touched yet: " + ", ".join(unknown) + "."
    return text + " You have touched every one of them."
