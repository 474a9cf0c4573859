"""The thesis' own Interaction and Completeness rules, so its tables can be recomputed from runs.

The thesis scored every recorded run after the fact, from states rather than from events:

1. Reset the level and execute the recorded action list **to its end**. The thesis did not stop at
   the goal, so neither do we: :class:`~escagent.env.EscGridEnv` keeps applying the dynamics after
   ``terminated`` (and after ``truncated``; the longest recorded list has 19,361 actions) exactly as
   the thesis' MiniGrid environment did, and :func:`replay_states` ignores both flags by design.
   Recorded runs of ``*_rand`` levels are replayed without a goal, as they were recorded.
2. After every action take the state: the agent's position and the thesis' matrix encoding
   (:mod:`escagent.metrics.matrix`). The state before the first action is not kept.
3. Compare consecutive states only: ``(s1, s2), (s2, s3), ...``. A run of 0 or 1 actions has no
   comparison, so it scores False on both metrics even if its single action reached the goal.

**Completeness** holds when, in some comparison, the list of ``'agent'`` cells of the later state
equals the list of ``'green'`` cells of the earlier or of the later state (a list comparison, as the
thesis wrote it: with two goal cells it could never hold).

**Interaction** holds when some check of :data:`CHECKS` fires in some comparison, counting only the
checks whose colours all occur in the level's initial matrix (the state after reset). Checks are
combined over comparisons with OR, except "Button_pressed", which the thesis combined with AND over
an initial False, so it never fires; that is kept (:attr:`ThesisCheck.combine`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Literal

from escagent.levels import Level, load_level

from .matrix import (
    AGENT,
    Matrix,
    Pos,
    agent_xy,
    base_matrix,
    cells_of,
    index_of,
    values_of,
    with_agent,
)

#: Event kinds after which the grid's letters are unchanged (only the agent moved or turned), so
#: the replay may reuse the previous matrix instead of re-reading ``grid_text()``.
_GRID_UNCHANGED = frozenset({"turned", "moved", "blocked", "goal_reached"})


@dataclass(frozen=True, slots=True)
class ThesisState:
    """One state as the thesis recorded it: agent position (x, y) and matrix encoding.

    ``index`` maps cell strings to positions of the grid *without* the agent (shared by every
    state whose grid letters are the same); :meth:`cells` overlays the agent, so it always equals
    :func:`~escagent.metrics.matrix.cells_of` on ``matrix``.
    """

    agent: Pos
    matrix: Matrix
    index: Mapping[str, tuple[Pos, ...]] = field(compare=False, repr=False)

    @classmethod
    def from_matrix(cls, matrix: Sequence[Sequence[str]]) -> ThesisState:
        """A state from a hand-written matrix; the agent is its single ``'agent'`` cell."""
        frozen: Matrix = tuple(tuple(row) for row in matrix)
        agents = cells_of(frozen, AGENT)
        if len(agents) != 1:
            raise ValueError(f"a state needs exactly one 'agent' cell, found {len(agents)}")
        return cls(agents[0], frozen, index_of(frozen))

    def cells(self, value: str) -> list[Pos]:
        """Positions (x, y) whose cell is ``value``, row by row."""
        found = [p for p in self.index.get(value, ()) if p != self.agent]
        return [self.agent] if value == AGENT else found


# ----------------------------------------------------------------------------- the checks


def _falsewall(prev: ThesisState, curr: ThesisState) -> bool:
    """The agent is outside the ring's interior in both states: x <= 3 or x >= 18, and
    y <= 5 or y >= 16 (the thesis' hard-coded 22 x 22 ring)."""
    return all((x <= 3 or x >= 18) and (y <= 5 or y >= 16) for x, y in (prev.agent, curr.agent))


def _vanished(colour: str) -> Callable[[ThesisState, ThesisState], bool]:
    """``colour`` cells in the earlier state and none in the later."""

    def check(prev: ThesisState, curr: ThesisState) -> bool:
        return bool(prev.cells(colour)) and not curr.cells(colour)

    return check


def _keycrate_made(prev: ThesisState, curr: ThesisState) -> bool:
    """No purple cell in the earlier state, some in the later."""
    return not prev.cells("purple") and bool(curr.cells("purple"))


def _keycrate_used(prev: ThesisState, curr: ThesisState) -> bool:
    """Purple cells in the earlier state and a different number of them in the later."""
    before = prev.cells("purple")
    return bool(before) and len(curr.cells("purple")) != len(before)


@dataclass(frozen=True, slots=True)
class ThesisCheck:
    """One of the thesis' interaction checks.

    ``requires``: colours that must all occur in the level's initial matrix for the check to
    count. ``combine``: how per-comparison results accumulate from an initial False ("or": fires
    once any comparison fires; "and": the thesis' Button_pressed, which therefore never fires).
    """

    name: str
    requires: tuple[str, ...]
    test: Callable[[ThesisState, ThesisState], bool]
    combine: Literal["or", "and"] = "or"


#: The thesis' checks in its order, by its names. (Its "Crate_moves" check was commented out in
#: the analysis that produced the published numbers and is therefore absent.)
CHECKS: dict[str, ThesisCheck] = {
    c.name: c
    for c in (
        ThesisCheck("FalseWall", ("brown",), _falsewall),
        ThesisCheck("Key_obtained", ("yellow",), _vanished("yellow")),
        ThesisCheck("Button_pressed", ("orange", "pink", "blue"), _vanished("blue"), "and"),
        ThesisCheck("KeyDoor_opened", ("yellow", "cyan"), _vanished("cyan")),
        ThesisCheck("KeyCrate_made", ("orange", "yellow"), _keycrate_made),
        ThesisCheck("KeyCrate_used", ("orange", "yellow"), _keycrate_used),
    )
}


def completed_between(prev: ThesisState, curr: ThesisState) -> bool:
    """The thesis' completion test of one comparison (see the module docstring)."""
    agent = curr.cells(AGENT)
    return agent == prev.cells("green") or agent == curr.cells("green")


# ----------------------------------------------------------------------------- replay and score


@dataclass(frozen=True, slots=True)
class ThesisScore:
    """The thesis' verdict on one run.

    ``fired``: every check's accumulated result (before the colour filter); ``counted``: the checks
    whose colours occur in the initial matrix, i.e. those that make ``interaction``.
    """

    completed: bool
    interaction: bool
    fired: dict[str, bool] = field(default_factory=dict)
    counted: tuple[str, ...] = ()
    steps: int = 0

    @property
    def interactions(self) -> tuple[str, ...]:
        """Names of the counted checks that fired."""
        return tuple(name for name in self.counted if self.fired[name])


def _as_level(level: str | Path | Level) -> Level:
    return level if isinstance(level, Level) else load_level(level)


def replay_states(
    level: str | Path | Level,
    actions: Iterable[int],
    *,
    random_goal: bool = False,
    seed: int | None = 0,
) -> tuple[ThesisState, list[ThesisState]]:
    """Execute ``actions`` on a fresh ``level`` to the end and return the initial state (after
    reset) and the state after every action.

    By default the goal of ``*_rand`` levels is not placed, as in the thesis' recordings; to score
    one of our episodes on such a level, pass ``random_goal=True`` and the episode's reset
    ``seed`` so that the goal is where the agent saw it. Raises ``ValueError`` for an action
    outside 0/1/2.
    """
    from escagent.env import EscGridEnv

    lvl = _as_level(level)
    env = EscGridEnv(lvl, random_goal=random_goal)
    env.reset(seed=seed)
    grid = base_matrix(env.grid_text())
    index = index_of(grid)
    initial = ThesisState(agent_xy(env), with_agent(grid, agent_xy(env)), index)
    states: list[ThesisState] = []
    for action in actions:
        _, _, _, _, info = env.step(action)  # terminated / truncated ignored on purpose
        if any(e.kind not in _GRID_UNCHANGED for e in info["events"]):
            grid = base_matrix(env.grid_text())
            index = index_of(grid)
        pos = agent_xy(env)
        states.append(ThesisState(pos, with_agent(grid, pos), index))
    return initial, states


def score_states(initial: ThesisState, states: Sequence[ThesisState]) -> ThesisScore:
    """Apply the thesis' rules to the states after each action (``initial`` only decides which
    checks count; it is never compared)."""
    present = values_of(initial.matrix)
    counted = tuple(n for n, c in CHECKS.items() if all(col in present for col in c.requires))
    fired = dict.fromkeys(CHECKS, False)
    completed = False
    for prev, curr in pairwise(states):
        for name, check in CHECKS.items():
            hit = check.test(prev, curr)
            fired[name] = (hit or fired[name]) if check.combine == "or" else (hit and fired[name])
        completed = completed or completed_between(prev, curr)
    return ThesisScore(
        completed=completed,
        interaction=any(fired[name] for name in counted),
        fired=fired,
        counted=counted,
        steps=len(states),
    )


def thesis_score(
    level: str | Path | Level,
    actions: Iterable[int],
    *,
    random_goal: bool = False,
    seed: int | None = 0,
) -> ThesisScore:
    """Replay ``actions`` on ``level`` and score them by the thesis' rules: the one call a sweep
    or report needs to put an episode of any agent beside the thesis' numbers (e.g.
    ``thesis_score(record.level, record.actions)``; see :func:`replay_states` for the goal of
    ``*_rand`` levels)."""
    initial, states = replay_states(level, actions, random_goal=random_goal, seed=seed)
    return score_states(initial, states)
