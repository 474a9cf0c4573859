"""The event reporter: what happened during one executed chunk of actions, in a few sentences.

It reads only the typed events of :mod:`escagent.types` (one list per environment step, as
``info["events"]`` gives them), never grid diffs or strings, plus an optional snapshot of the state
after the chunk for the closing line. Runs of the same move are compressed ("Moved right 4 cells,
from (5,8) to (9,8).", "Turned left twice, now facing up."); everything else that happened inside a
run follows it as its own sentence, in the order it happened.

Colour terms by default; ``mode="names"`` names the objects (an ablation switch).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from escagent import types as ev
from escagent import vocab
from escagent.types import Event, Pos, Snapshot

from . import terms as t
from .sentences import NOTES, STAY_SENTENCES

if TYPE_CHECKING:
    from escagent.env import EscGridEnv

StepEvents = Sequence[Event | Mapping[str, Any]]

# --------------------------------------------------------------------------- steps


@dataclass(frozen=True)
class Step:
    """One environment step, classified: ``kind`` is "turn", "move", "push", "blocked", "stay"
    (forward did something but the agent stayed) or "none" (no events at all)."""

    index: int  # 1-based within the chunk
    kind: str
    events: tuple[Event, ...]
    direction: int | None  # the direction of the move, push or block

    def first(self, cls: type[Any]) -> Any:
        return next(e for e in self.events if isinstance(e, cls))


#: Events that change the world while the agent stays in place.
_STAY_TYPES: tuple[type[Event], ...] = (
    ev.KeyCrateMade,
    ev.KeyCrateDuplicated,
    ev.CarriedKeyUsedUp,
    ev.KeyDoorOpened,
)


def _as_event(item: Event | Mapping[str, Any]) -> Event:
    if isinstance(item, Event):
        return item
    return ev.event_from_dict(dict(item))


def classify(index: int, events: Iterable[Event | Mapping[str, Any]]) -> Step:
    """Classify one step's events (dicts from ``Event.to_dict`` are accepted too)."""
    evs = tuple(_as_event(e) for e in events)
    kinds = {type(e) for e in evs}
    if ev.Turned in kinds:
        return Step(index, "turn", evs, None)
    if ev.CratePushed in kinds:
        p = next(e for e in evs if isinstance(e, ev.CratePushed))
        return Step(index, "push", evs, t.direction_of(p.from_pos, p.to_pos))
    if ev.Moved in kinds:
        m = next(e for e in evs if isinstance(e, ev.Moved))
        return Step(index, "move", evs, t.direction_of(m.from_pos, m.to_pos))
    if ev.Blocked in kinds:
        b = next(e for e in evs if isinstance(e, ev.Blocked))
        return Step(index, "blocked", evs, t.direction_of(b.agent_pos, b.at))
    if any(isinstance(e, _STAY_TYPES) for e in evs):
        return Step(index, "stay", evs, None)
    return Step(index, "none", evs, None)


def split_steps(events: Iterable[Event | Mapping[str, Any]]) -> list[list[Event]]:
    """Cut a flat event list (several steps' events concatenated) back into steps.

    A step starts with a turn, a block, a push, a key pick-up, a key door opening or a change in
    place; a ``Moved`` joins the step before it only when that step pushed a crate, picked up a
    key or opened a key door and has not moved yet. Button, door and goal events never start one.
    """
    steps: list[list[Event]] = []
    for item in events:
        e = _as_event(item)
        cur = steps[-1] if steps else None
        if cur is not None and _continues(cur, e):
            cur.append(e)
        else:
            steps.append([e])
    return steps


_FOLLOWERS = (ev.ButtonPressed, ev.ButtonReleased, ev.DoorsOpened, ev.DoorsClosed, ev.GoalReached)


def _continues(cur: list[Event], e: Event) -> bool:
    if isinstance(e, _FOLLOWERS):
        return True
    if isinstance(e, ev.Moved):
        leads = any(
            isinstance(x, ev.CratePushed | ev.KeyPickedUp)
            or (isinstance(x, ev.KeyDoorOpened) and x.by == "agent")
            for x in cur
        )
        return leads and not any(isinstance(x, ev.Moved) for x in cur)
    return False


# --------------------------------------------------------------------------- runs


def _same_push(a: Step, b: Step) -> bool:
    pa, pb = a.first(ev.CratePushed), b.first(ev.CratePushed)
    return a.direction == b.direction and pa.to_pos == pb.from_pos


#: Whether step ``b`` extends the run that ends with step ``a`` (same kind already checked).
_EXTENDS: dict[str, Callable[[Step, Step], bool]] = {
    "turn": lambda a, b: True,
    "move": lambda a, b: a.direction == b.direction,
    "push": _same_push,
    "blocked": lambda a, b: a.first(ev.Blocked) == b.first(ev.Blocked),
    "stay": lambda a, b: False,
    "none": lambda a, b: True,
}


def group_runs(steps: Sequence[Step], compress: bool = True) -> list[list[Step]]:
    """Consecutive steps that make one sentence (every step alone when ``compress`` is off)."""
    runs: list[list[Step]] = []
    for step in steps:
        last = runs[-1][-1] if runs else None
        if (
            compress
            and last is not None
            and last.kind == step.kind
            and _EXTENDS[step.kind](last, step)
        ):
            runs[-1].append(step)
        else:
            runs.append([step])
    return runs


# --------------------------------------------------------------------------- sentences

P = t.fmt_pos


def _kind_items(items: Sequence[tuple[str, Pos]], mode: t.ReportMode) -> str:
    """Cells met along a path, in path order: "the brown cell at (18,8)", "the brown cells at
    (3,8) and (4,8)", "the brown cells from (18,16) to (18,11)" (three or more in a row)."""
    groups: list[tuple[str, list[Pos]]] = []
    for kind, pos in items:
        if groups and groups[-1][0] == kind and _adjacent(groups[-1][1][-1], pos):
            groups[-1][1].append(pos)
        else:
            groups.append((kind, [pos]))
    parts = []
    for kind, positions in groups:
        noun = t.noun(kind, mode, plural=len(positions) > 1)
        if len(positions) >= 3:
            parts.append(f"the {noun} from {P(positions[0])} to {P(positions[-1])}")
        else:
            parts.append(f"the {noun} at {t.join_words([P(p) for p in positions])}")
    return t.join_words(parts)


def _adjacent(a: Pos, b: Pos) -> bool:
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1


def _turn_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    words: list[list[Any]] = []
    for step in run:
        turn = step.first(ev.Turned)
        word = "left" if turn.to_dir == (turn.from_dir - 1) % 4 else "right"
        if words and words[-1][0] == word:
            words[-1][1] += 1
        else:
            words.append([word, 1])
    said = [w if n == 1 else f"{w} {t.times(n)}" for w, n in words]
    facing = t.DIRECTIONS[run[-1].first(ev.Turned).to_dir]
    return [f"Turned {', then '.join(said)}, now facing {facing}."]


def _move_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    moves = [s.first(ev.Moved) for s in run]
    d = t.DIRECTIONS[run[0].direction] if run[0].direction is not None else "forward"
    text = f"Moved {d} {t.cells_word(len(moves))}, from {P(moves[0].from_pos)} to "
    text += P(moves[-1].to_pos)
    crossed = [(m.entered_object, m.to_pos) for m in moves[:-1] if m.entered_object]
    if crossed:
        text += ", crossing " + _kind_items(crossed, mode)
    out = [text + "."]
    last = moves[-1]
    if last.entered_object and last.entered_object != "goal":
        out.append(f"You now stand on {t.at(last.entered_object, last.to_pos, mode)}.")
    return out


def _push_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    pushes = [s.first(ev.CratePushed) for s in run]
    moves = [s.first(ev.Moved) for s in run]
    crate = t.CRATE_KIND_BY_COLOUR.get(pushes[0].colour, "crate")
    d = t.DIRECTIONS[run[0].direction] if run[0].direction is not None else "forward"
    out = [
        f"Pushed {t.the(crate, mode)} {d} {t.cells_word(len(pushes))}, from "
        f"{P(pushes[0].from_pos)} to {P(pushes[-1].to_pos)}; you moved from "
        f"{P(moves[0].from_pos)} to {P(moves[-1].to_pos)}."
    ]
    first = pushes[0]
    if first.uncovered_object:
        out.append(f"It uncovered {t.at(first.uncovered_object, first.from_pos, mode)}.")
    passed = [(p.covered_object, p.to_pos) for p in pushes[:-1] if p.covered_object]
    if passed:
        out.append(f"On the way it passed over {_kind_items(passed, mode)}.")
    final = pushes[-1]
    if final.covered_object:
        out.append(f"It now lies on {t.at(final.covered_object, final.to_pos, mode)}.")
    last = moves[-1]
    if last.entered_object and last.entered_object != "goal":
        out.append(f"You now stand on {t.at(last.entered_object, last.to_pos, mode)}.")
    return out


def _blocked_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    b: ev.Blocked = run[0].first(ev.Blocked)
    d = t.DIRECTIONS[run[0].direction] if run[0].direction is not None else "forward"
    n = len(run)
    head = f"Could not move {d}" if n == 1 else f"Tried {t.times(n)} to move {d}"
    head += f" from {P(b.agent_pos)}"
    if b.object == "edge":
        return [f"{head}: that is the edge of the grid."]
    if b.object in ("crate", "key_crate"):
        if b.beyond_object == "edge":
            behind = "the edge of the grid"
        elif b.beyond_object:
            behind = t.at(b.beyond_object, _ahead(b.at, run[0].direction), mode)
        else:
            behind = "something"
        return [f"{head}: {t.at(b.object, b.at, mode)} did not move; behind it is {behind}."]
    return [f"{head}: {t.at(b.object, b.at, mode)} is in the way."]


def _ahead(pos: Pos, direction: int | None) -> Pos:
    dx, dy = vocab.DIRECTION_VECTORS[direction if direction is not None else 0]
    return (pos[0] + dx, pos[1] + dy)


def _stay_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    out: list[str] = []
    for e in run[0].events:
        render = STAY_SENTENCES.get(type(e))
        if render is not None:
            out.append(render(e, mode))
    return out


def _none_run(run: list[Step], mode: t.ReportMode) -> list[str]:
    return [f"Nothing happened ({t.times(len(run))})."]


_RUN_SENTENCES: dict[str, Callable[[list[Step], t.ReportMode], list[str]]] = {
    "turn": _turn_run,
    "move": _move_run,
    "push": _push_run,
    "blocked": _blocked_run,
    "stay": _stay_run,
    "none": _none_run,
}

#: Events a run's main sentence already tells. (Button presses and releases need no sentence:
#: the push sentence says what the crate now lies on or uncovered, and door changes follow.)
_CONSUMED: dict[str, tuple[type[Event], ...]] = {
    "turn": (ev.Turned,),
    "move": (ev.Moved,),
    "push": (ev.CratePushed, ev.Moved),
    "blocked": (ev.Blocked,),
    "stay": _STAY_TYPES,
    "none": (),
}


def _notes(run: list[Step], mode: t.ReportMode) -> list[str]:
    out: list[str] = []
    for step in run:
        for e in step.events:
            if isinstance(e, _CONSUMED[step.kind]):
                continue
            render = NOTES.get(type(e))
            text = render(e, mode) if render is not None else None
            if text:
                out.append(text)
    return out


# --------------------------------------------------------------------------- the report


def _label(run: list[Step]) -> str:
    a, b = run[0].index, run[-1].index
    return f"Step {a}: " if a == b else f"Steps {a}-{b}: "


def closing_sentence(after: Snapshot, mode: t.ReportMode) -> str:
    """ "Now you are at (11,8), facing right, carrying nothing." (plus what the agent stands on)."""
    text = (
        f"Now you are at {P(after.agent_pos)}, facing {t.DIRECTIONS[after.agent_dir]}, "
        f"carrying {t.carried_phrase(after.carrying, mode)}"
    )
    under = after.cells.get(after.agent_pos)
    if under is not None and under != "goal":
        text += f", standing on {t.a(under, mode)}"
    return text + "."


def report_steps(
    steps: Sequence[StepEvents],
    after: Snapshot | EscGridEnv | None = None,
    mode: t.ReportMode = "colours",
    compress: bool = True,
    numbered: bool = False,
) -> str:
    """The report of one executed chunk.

    Args:
        steps: one event list per executed environment step, in order (``info["events"]``; dicts
            from ``Event.to_dict`` work too). :func:`split_steps` recovers them from a flat list.
        after: the state after the chunk (an environment or a snapshot) for the closing line
            "Now you are at ..."; left out when None.
        mode: ``"colours"`` (default) or ``"names"``.
        compress: one sentence per run of the same move (default) or one per step.
        numbered: prefix each sentence group with the chunk's step numbers ("Steps 1-4: ").
    Returns:
        Sentences, one run per line, then the closing line and whether the goal was reached.
    """
    from .state import as_snapshot

    mode = t.check_mode(mode)
    classified = [classify(i, events) for i, events in enumerate(steps, start=1)]
    lines: list[str] = []
    for run in group_runs(classified, compress):
        sentences = _RUN_SENTENCES[run[0].kind](run, mode) + _notes(run, mode)
        lines.append((_label(run) if numbered else "") + " ".join(sentences))
    if not classified:
        lines.append("No action was executed.")
    if after is not None:
        lines.append(closing_sentence(as_snapshot(after), mode))
    reached = any(isinstance(e, ev.GoalReached) for s in classified for e in s.events)
    lines.append("The goal is reached." if reached else "The goal is not reached yet.")
    return "\n".join(lines)
