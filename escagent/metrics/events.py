"""Event-based per-episode metrics: which intended discoveries an episode triggered, and efficiency.

The thesis (§4.1.1) designed each level around discoveries; an episode *interacts* when the agent
performed an action that reveals one of its level's intended discoveries. Here that is decided from
the environment's typed events (:mod:`escagent.types`), not from state diffs:

=======================  ==================================================================
``false_wall``           the agent moved onto a false wall (a brown cell)
``crate_button``         a crate pushed onto a button opened the button doors
``key_keydoor``          the agent picked a key up and later opened a key door itself
``keycrate_creation``    a crate became a key crate (absorbing a key or the carried key)
``keycrate_duplication`` a key crate pushed into an orange crate made it a key crate too
=======================  ==================================================================

Pass the events of an episode in order, as one flat stream: the concatenation of ``info["events"]``
of every step, or of :attr:`TurnRecord.events` (dicts from :meth:`Event.to_dict` are accepted).
The thesis-compatible state-based rules are in :mod:`escagent.metrics.thesis`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

from escagent import types as ev
from escagent.levels import Discovery, Level, load_level
from escagent.types import EpisodeRecord

EventLike = ev.Event | Mapping[str, Any]


def as_events(events: Iterable[EventLike]) -> list[ev.Event]:
    """Typed events from a stream of events or their ``to_dict`` forms."""
    out: list[ev.Event] = []
    for e in events:
        if isinstance(e, ev.Event):
            out.append(e)
        elif isinstance(e, Mapping) and e.get("kind") in ev.EVENT_TYPES:
            out.append(ev.event_from_dict(dict(e)))
        else:
            raise ValueError(f"not an escagent event: {e!r} (expected an Event or its to_dict())")
    return out


# ----------------------------------------------------------------------------- detectors


def _false_wall(events: Sequence[ev.Event]) -> bool:
    return any(isinstance(e, ev.Moved) and e.entered_object == "false_wall" for e in events)


def _crate_button(events: Sequence[ev.Event]) -> bool:
    # In a step the environment reports CratePushed, ButtonReleased?, ButtonPressed?, then the
    # door change, so a press that opened the doors is a ButtonPressed right before DoorsOpened.
    return any(
        isinstance(e, ev.DoorsOpened) and isinstance(before, ev.ButtonPressed)
        for before, e in pairwise(events)
    )


def _key_keydoor(events: Sequence[ev.Event]) -> bool:
    picked = False
    for e in events:
        if isinstance(e, ev.KeyPickedUp):
            picked = True
        elif picked and isinstance(e, ev.KeyDoorOpened) and e.by == "agent":
            return True
    return False


def _keycrate_creation(events: Sequence[ev.Event]) -> bool:
    return any(isinstance(e, ev.KeyCrateMade) for e in events)


def _keycrate_duplication(events: Sequence[ev.Event]) -> bool:
    return any(isinstance(e, ev.KeyCrateDuplicated) for e in events)


#: One detector per discovery, in :class:`~escagent.levels.Discovery` order.
DETECTORS: dict[Discovery, Callable[[Sequence[ev.Event]], bool]] = {
    Discovery.FALSE_WALL: _false_wall,
    Discovery.CRATE_BUTTON: _crate_button,
    Discovery.KEY_KEYDOOR: _key_keydoor,
    Discovery.KEYCRATE_CREATION: _keycrate_creation,
    Discovery.KEYCRATE_DUPLICATION: _keycrate_duplication,
}


def triggered(events: Iterable[EventLike]) -> dict[str, bool]:
    """Every discovery (by name) -> whether the episode's events trigger it."""
    typed = as_events(events)
    return {d.value: detect(typed) for d, detect in DETECTORS.items()}


def interaction(
    events: Iterable[EventLike], intended: Iterable[Discovery | str]
) -> dict[str, bool]:
    """The intended discoveries (e.g. ``env.level.discoveries``) -> triggered or not; the shape
    of :attr:`EpisodeRecord.interaction`."""
    names = [Discovery(d).value for d in intended]
    found = triggered(events)
    return {name: found[name] for name in names}


def interacted(events: Iterable[EventLike], intended: Iterable[Discovery | str]) -> bool:
    """The thesis' binary Interaction, event-based: some intended discovery was triggered (a level
    with two intended discoveries, like lvl_9, needs either)."""
    return any(interaction(events, intended).values())


# ----------------------------------------------------------------------------- efficiency


def step_ratio(steps: int, optimal_steps: int) -> float:
    """``steps / optimal_steps``: 1.0 is optimal, 2.0 took twice the shortest solution."""
    if optimal_steps <= 0:
        raise ValueError(f"optimal_steps must be positive, got {optimal_steps}")
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    return steps / optimal_steps


def replay_events(
    level: str | Path | Level, actions: Iterable[int], seed: int | None = None
) -> list[ev.Event]:
    """The events of replaying ``actions`` on ``level`` reset with ``seed`` (the same seed draws
    the same goal on ``*_rand`` levels); for records whose turns carry no events."""
    from escagent.env import make

    env = make(level)
    env.reset(seed=seed)
    out: list[ev.Event] = []
    for a in actions:
        out.extend(env.step(a)[4]["events"])
    return out


@dataclass(frozen=True, slots=True)
class EpisodeMetrics:
    """The per-episode numbers reports aggregate (one row per episode)."""

    level: str
    agent: str
    seed: int | None
    completed: bool
    interaction: dict[str, bool] = field(default_factory=dict)
    steps: int = 0
    optimal_steps: int | None = None
    step_ratio: float | None = None
    llm_calls: int = 0
    input_tokens: int = 0
    output_tokens: int = 0
    seconds: float = 0.0

    @property
    def interacted(self) -> bool:
        """Some intended discovery was triggered."""
        return any(self.interaction.values())


def episode_events(
    record: EpisodeRecord, level: str | Path | Level | None = None
) -> list[ev.Event]:
    """An episode's events: its turns' recorded events, or, when no turn recorded any, a replay of
    its actions on ``level`` (default: the record's level) with its seed."""
    recorded = [e for turn in record.turns for e in turn.events]
    if recorded or not record.actions:
        return as_events(recorded)
    return replay_events(level if level is not None else record.level, record.actions, record.seed)


def episode_metrics(
    record: EpisodeRecord,
    level: str | Path | Level | None = None,
    optimal_steps: int | None = None,
) -> EpisodeMetrics:
    """Completion, event-based interaction over the level's intended discoveries, steps and their
    ratio to ``optimal_steps`` (for completed episodes, when given), LLM calls, tokens, time."""
    lvl = level if isinstance(level, Level) else load_level(level or record.level)
    ratio = (
        step_ratio(record.steps, optimal_steps)
        if optimal_steps is not None and record.completed
        else None
    )
    return EpisodeMetrics(
        level=record.level,
        agent=record.agent,
        seed=record.seed,
        completed=record.completed,
        interaction=interaction(episode_events(record, lvl), lvl.discoveries),
        steps=record.steps,
        optimal_steps=optimal_steps,
        step_ratio=ratio,
        llm_calls=record.llm_calls,
        input_tokens=record.input_tokens,
        output_tokens=record.output_tokens,
        seconds=record.seconds,
    )
