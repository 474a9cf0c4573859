"""Sentences for single events: changes in place (key crates made, duplicated, a key door opened
by a key crate) and the notes told after a move or push run (a key picked up, a key door opened by
the agent, doors opening or closing, the goal reached), in colour terms or object names.

The event reporter (:mod:`.events`) picks them from :data:`STAY_SENTENCES` and :data:`NOTES` by
event type; a new event kind is one function and one row here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from escagent import types as ev
from escagent.types import Event

from . import terms as t
from .shapes import cell_list

P = t.fmt_pos


_KEY = "key"  # the kind an agent carries


def _gone(mode: t.ReportMode) -> str:
    """The carried key is gone (the agent's colour tells)."""
    if mode == "colours":
        return f"the {t.term(_KEY).look} object you carried is gone"
    return "your key is used up"


def _key_crate_made(e: ev.KeyCrateMade, mode: t.ReportMode) -> str:
    crate = t.at("crate", e.at, mode)
    if e.how == "key_absorbed" and e.key_pos is not None:
        key = t.at(_KEY, e.key_pos, mode)
        if mode == "colours":
            return (
                f"You pushed {crate} into {key}: the yellow cell vanished and the orange cell "
                "turned purple. Nothing moved."
            )
        return (
            f"You pushed {crate} into {key}: the crate absorbed the key and is now a purple "
            "key crate. Nothing moved."
        )
    if mode == "colours":
        return (
            f"You pushed {crate}: it did not move but turned purple, and {_gone(mode)} (you are "
            "drawn red again)."
        )
    return (
        f"You pushed {crate} into another crate: it did not move but became a purple key crate "
        f"with your key; {_gone(mode)} and you are drawn red again."
    )


def _carried_key_used_up(e: ev.CarriedKeyUsedUp, mode: t.ReportMode) -> str:
    crate = t.at("key_crate", e.at, mode)
    if mode == "colours":
        return (
            f"You pushed {crate}: it did not move and stayed purple, and {_gone(mode)} (you are "
            "drawn red again)."
        )
    return (
        f"You pushed {crate} into another crate: it did not move and stays a key crate; "
        f"{_gone(mode)} and you are drawn red again."
    )


def _key_crate_opened_door(e: ev.KeyDoorOpened, mode: t.ReportMode) -> str:
    if e.crate_pos is None:
        return f"{t.at('key_door', e.at, mode).capitalize()} vanished."
    crate, door = t.at("key_crate", e.crate_pos, mode), t.at("key_door", e.at, mode)
    if mode == "colours":
        return (
            f"You pushed {crate} into {door}: the cyan cell vanished and the purple cell turned "
            "orange. Nothing moved."
        )
    return (
        f"You pushed {crate} into {door}: the door vanished and the crate is an orange crate "
        "again. Nothing moved."
    )


def _duplicated(e: ev.KeyCrateDuplicated, mode: t.ReportMode) -> str:
    src, dst = t.at("key_crate", e.source, mode), t.at("crate", e.target, mode)
    if mode == "colours":
        return f"You pushed {src} into {dst}: the orange cell turned purple. Nothing moved."
    return f"You pushed {src} into {dst}: it became a purple key crate too. Nothing moved."


STAY_SENTENCES: dict[type[Event], Callable[[Any, t.ReportMode], str]] = {
    ev.KeyCrateMade: _key_crate_made,
    ev.CarriedKeyUsedUp: _carried_key_used_up,
    ev.KeyDoorOpened: _key_crate_opened_door,
    ev.KeyCrateDuplicated: _duplicated,
}


# --------------------------------------------------------------------------- notes
# Sentences for events inside a move or push run, told after the run's main sentence.


def _key_picked_up(e: ev.KeyPickedUp, mode: t.ReportMode) -> str:
    if mode == "colours":
        return (
            f"At {P(e.at)} the yellow cell vanished as you walked into it; you are now drawn "
            f"purple and carry {t.carried_phrase(_KEY, mode)}."
        )
    return f"At {P(e.at)} you picked up {t.the(_KEY, mode)}; you are now drawn purple."


def _key_door_by_agent(e: ev.KeyDoorOpened, mode: t.ReportMode) -> str | None:
    if e.by != "agent":
        return None
    if mode == "colours":
        return (
            f"At {P(e.at)} the cyan cell vanished as you walked into it; {_gone(mode)} and you "
            "are drawn red again."
        )
    return (
        f"At {P(e.at)} your key opened {t.the('key_door', mode)}: the door vanished, "
        f"{_gone(mode)} and you are drawn red again."
    )


def _doors(e: ev.DoorsOpened | ev.DoorsClosed, mode: t.ReportMode) -> str:
    opened = isinstance(e, ev.DoorsOpened)
    many = len(e.positions) > 1
    at = cell_list(e.positions)
    if mode == "colours":
        kind = "button_door" if opened else "open_button_door"
        where = f"The {t.noun(kind, mode, plural=many)} at {at}"
        return where + (" turned hollow." if opened else " turned solid blue again.")
    return f"The blue door{'s' if many else ''} at {at} {'opened' if opened else 'closed'}."


def _goal(e: ev.GoalReached, mode: t.ReportMode) -> str:
    if mode == "colours":
        return f"You reached the goal, the green cell at {P(e.at)}."
    return f"You reached {t.at('goal', e.at, mode)}."


NOTES: dict[type[Event], Callable[[Any, t.ReportMode], str | None]] = {
    ev.KeyPickedUp: _key_picked_up,
    ev.KeyDoorOpened: _key_door_by_agent,
    ev.DoorsOpened: _doors,
    ev.DoorsClosed: _doors,
    ev.GoalReached: _goal,
}
