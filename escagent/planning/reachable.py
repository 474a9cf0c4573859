"""A cheap proof that a test situation cannot come up: colour counts under the verified rules.

The explorer's test search (:func:`escagent.planning.believed.search`) moves only through
interactions the memory predicts; a situation it cannot reach costs it its whole budget before it
gives up (issue 18: re-runs on a filled memory spent 5-6 such searches per episode, about a second
each, on lvl_9). :func:`unreachable` proves many of them out of reach without a search, over an
abstraction of the believed world that forgets where things are and keeps only *how many* cells of
each colour exist (0, 1, or "2 or more") and what the agent carries:

- walking into a colour applies what the memory predicts: a pick-up takes one cell of it into the
  agent's hands, opening a door uses one cell of it and the carried object;
- pushing a crate applies the predicted push: a crate that changes colour, a target that changes
  colour or disappears, a key the agent loses; a crate that moves changes no count;
- everything else a rule could remove (doors vanishing on a button, cells covered by crates) is
  kept, and any two colours present count as neighbours.

Every predicted interaction of the believed world maps to a step of the abstraction, and the
abstraction drops only counts a predicted rule consumes, so it reaches a superset of the colour
combinations the search can: a situation the abstraction cannot raise the search cannot reach
either (sound; dropping it loses no test). It catches, e.g., a key crate (made by pushing a crate
into the only key) meeting a key, two keys at once where there is one, and a button pressed by a
crate whose push onto the button is itself still untested (the push is the test that comes up).
Cost: a breadth-first search over at most a few hundred abstract states.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from escagent.memory.knowledge import Knowledge
from escagent.memory.truth import PushOutcome
from escagent.vocab import COLOURS, GOAL_COLOUR

from .believed import VANISHED, Belief, Press, Push, Release, Situation, Walk, colour

#: Counts are kept up to this value, which stands for "this many or more".
MANY = 2
#: Abstract states explored before giving up (then nothing is claimed unreachable).
MAX_STATES = 20000

_INDEX = {c: i for i, c in enumerate(COLOURS)}
State = tuple[tuple[int, ...], str | None]


def unreachable(k: Knowledge, b: Belief, situations: Iterable[Situation]) -> set[Situation]:
    """The ``situations`` no sequence of interactions predicted by ``k`` can raise from ``b``
    (see the module docstring); empty when the abstraction grows too large to explore."""
    wanted = set(situations)
    if not wanted:
        return set()
    raised: set[Situation] = set()
    for state in _states(k, b):
        if state is None:
            return set()
        raised |= {s for s in wanted - raised if _raises(k, state, s)}
        if raised == wanted:
            return set()
    return wanted - raised


def _start(b: Belief) -> State:
    counts = [0] * len(COLOURS)
    for code in (*b.cells, *b.under):
        c = colour(code - VANISHED if code >= VANISHED else code)
        if c is not None:
            counts[_INDEX[c]] = min(MANY, counts[_INDEX[c]] + 1)
    return tuple(counts), b.carrying


def _states(k: Knowledge, b: Belief) -> Iterator[State | None]:
    """Every abstract state reachable from ``b``; a final None when there were too many."""
    start = _start(b)
    seen = {start}
    todo = [start]
    while todo:
        state = todo.pop()
        yield state
        for nxt in _successors(k, state):
            if nxt not in seen:
                if len(seen) >= MAX_STATES:
                    yield None
                    return
                seen.add(nxt)
                todo.append(nxt)


def _present(counts: tuple[int, ...]) -> list[str]:
    return [c for c, n in zip(COLOURS, counts, strict=True) if n]


def _successors(k: Knowledge, state: State) -> Iterator[State]:
    counts, carrying = state
    present = _present(counts)
    for c in present:
        if c == GOAL_COLOUR:
            continue
        what = k.walk(c, carrying)
        if what == "picked_up":
            for left in _minus(counts, c):
                yield left, c
        elif what == "opened":
            for left in _minus(counts, c):
                yield left, None
        elif what == "push":
            for t in [None, *present]:
                if t == GOAL_COLOUR or (t == c and counts[_INDEX[c]] < 2):
                    continue
                p = k.push(c, t, carrying)
                if p is None or p.moved:
                    continue  # a test, or a crate that moved (no count changes)
                yield from _pushed(counts, carrying, c, t, p)


def _pushed(
    counts: tuple[int, ...], carrying: str | None, x: str, t: str | None, p: PushOutcome
) -> Iterator[State]:
    options = [counts]
    if p.becomes:
        options = [_plus(n, p.becomes) for o in options for n in _minus(o, x)]
    if t is not None and (p.target_becomes or p.target_disappears):
        options = [n for o in options for n in _minus(o, t)]
        if p.target_becomes:
            options = [_plus(o, p.target_becomes) for o in options]
    held = None if p.loses_key else carrying
    for o in options:
        yield o, held


def _minus(counts: tuple[int, ...], c: str) -> list[tuple[int, ...]]:
    """One cell of ``c`` fewer ("2 or more" may stay so)."""
    i = _INDEX[c]
    less = (*counts[:i], counts[i] - 1, *counts[i + 1 :])
    return [less, counts] if counts[i] == MANY else [less]


def _plus(counts: tuple[int, ...], c: str) -> tuple[int, ...]:
    i = _INDEX[c]
    return (*counts[:i], min(MANY, counts[i] + 1), *counts[i + 1 :])


def _raises(k: Knowledge, state: State, s: Situation) -> bool:
    """Whether ``s`` may come up in ``state`` (its colours are present, the agent carries what
    it needs, and the interaction before it is predicted)."""
    counts, carrying = state

    def has(c: str | None, n: int = 1) -> bool:
        return c is None or counts[_INDEX[c]] >= n

    if isinstance(s, Walk):
        return carrying == s.carrying and has(s.target)
    if isinstance(s, Push):
        two = 2 if s.target == s.mover else 1
        pushes = k.walk(s.mover, carrying) == "push"
        return carrying == s.carrying and pushes and has(s.mover) and has(s.target, two)
    if not (has(s.mover) and has(s.button) and k.walk(s.mover, carrying) == "push"):
        return False
    if isinstance(s, Press):  # the push onto the button must be predicted to move the crate
        p = k.push(s.mover, s.button, carrying)
        return p is not None and p.moved
    assert isinstance(s, Release)  # the push off the button must be predicted to move it
    return any(
        (p := k.push(s.mover, t, carrying)) is not None and p.moved
        for t in [None, *_present(counts)]
    )
