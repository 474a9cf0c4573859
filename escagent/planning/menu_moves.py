"""Which menu option performs a move of the explorer's planner.

The explorer (:mod:`escagent.agents.explorer`) plans in interactions: a :class:`Move` walks into
one cell facing one way (a test, a use, a push of one cell, the goal). The ``choices`` menu words
the same interactions as options. :func:`option_for` finds the option that realises a move, so
the explorer can act through the menu the LLM sees (a test that the menu never hides the move a
systematic agent needs, and the expert of ``escagent train data``).
"""

from __future__ import annotations

from escagent.types import Snapshot
from escagent.vocab import BY_KIND

from .believed import Move
from .menu import Menu


def option_for(menu: Menu, snap: Snapshot, move: Move) -> int | None:
    """The number of the option of ``menu`` performing ``move`` from the state ``snap``: the
    goal option for a move onto the goal, the one-cell push of that cell in that direction (or the
    step that is that push, when the agent already stands before the cell facing it), else a test
    or use of a cell of the same colour; None when no option does."""
    cell = (move.cell % snap.width, move.cell // snap.width)
    kind = snap.cells.get(cell)
    colour = BY_KIND[kind].colour if kind else None
    for number, option in enumerate(menu.options, 1):
        spec = option.spec
        if kind == "goal" and option.kind == "goal":
            return number
        if option.kind == "push" and (spec.cell, spec.direction, spec.n) == (cell, move.d, 1):
            return number
        if option.kind == "step" and (option.end, spec.direction) == (cell, move.d):
            return number
        if option.kind in ("test", "use") and option.end is not None:
            end_kind = snap.cells.get(option.end)
            if end_kind is not None and BY_KIND[end_kind].colour == colour:
                return number
    return None
