"""Following a plan of the explorer's planner through the ``choices`` menu.

The explorer (:mod:`escagent.agents.explorer`) plans in interactions (:class:`~.believed.Move`:
walk into one cell, facing one way) over believed states, and walks between them with the path
planner. A planner that acts through the menu one option per turn (the discovery agent's advice,
the ``explorer`` training expert) needs two things to follow such a plan: where on the plan the
agent now is (:func:`resume_at`, after walking some steps or doing an interaction), and which
option makes the next interaction (:func:`menu_option`: exactly, or the first step of the way
to where it is made; the side a cell is entered from matters: walking into a crate from above
pushes it down).
"""

from __future__ import annotations

from escagent.types import Snapshot

from .believed import Belief, Found, Model, Move
from .menu import Menu
from .paths import plan_path
from .probes import passable_test


def plan_states(start: Belief, found: Found) -> list[Belief] | None:
    """The believed state before each move of ``found`` (planned from ``start``); None when the
    plan predicts no state somewhere before its last move."""
    states = [start, *(p for p in found.predicted[:-1] if p is not None)]
    return states if len(states) == len(found.moves) else None


def resume_at(states: list[Belief], found: Found, model: Model, belief: Belief) -> int | None:
    """Which move of the plan ``found`` (``states``: :func:`plan_states`) the agent in ``belief``
    makes next: the last whose state before it has the cells and load of ``belief``, with the cell
    it is made from in reach (walking is free in the plan); None: the agent is off the plan."""
    region = model.region(belief)
    here = (belief.cells, belief.under, belief.carrying)
    at = [
        i
        for i, s in enumerate(states)
        if (s.cells, s.under, s.carrying) == here and region >> (8 * found.moves[i].approach) & 1
    ]
    return at[-1] if at else None


def menu_option(menu: Menu, snap: Snapshot, model: Model, move: Move) -> tuple[int, bool] | None:
    """The option of ``menu`` for the interaction ``move`` from the state ``snap``: one doing it
    exactly (``True``: the goal, the one-cell push of that cell that way, the step into it, a
    test or use entering that cell facing that way), else the one-cell step that starts the
    shortest way, over what ``model`` believes walkable, to where it is made (``False``); None
    when neither is listed. (:func:`~.menu_moves.option_for` matches a test by colour, whatever
    the cell and side: right for a systematic survey, wrong for a move whose side matters.)"""
    cell = model.geo.xy(move.cell)
    kind = snap.cells.get(cell)
    for number, o in enumerate(menu.options, 1):
        spec = o.spec
        if kind == "goal" and o.kind == "goal":
            return number, True
        if o.kind == "push" and (spec.cell, spec.direction, spec.n) == (cell, move.d, 1):
            return number, True
        if o.kind == "step" and (o.end, spec.direction) == (cell, move.d):
            return number, True
        facing = _facing(snap.agent_dir, [s.action for s in o.steps])
        if o.kind in ("test", "use") and o.end == cell and facing == move.d:
            return number, True
    x, y = snap.agent_pos
    leg = plan_path(
        (x, y, snap.agent_dir),
        [cell],
        passable_test(model, Belief.of(snap)),
        snap.width,
        snap.height,
        face=move.d,
        enter_last=False,
    )
    if leg.actions is None:
        return None
    d = _facing(snap.agent_dir, [*leg.actions, 2])
    for number, o in enumerate(menu.options, 1):
        if o.kind == "step" and o.spec.direction == d:
            return number, False
    return None


def _facing(d: int, actions: list[int]) -> int | None:
    """The direction of the first forward step of ``actions`` from direction ``d`` (0 turns
    left, 1 right, 2 forward), None without one."""
    for a in actions:
        if a == 2:
            return d
        d = (d + (1 if a == 1 else -1)) % 4
    return None
