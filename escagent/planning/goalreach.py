"""A cheap proof that no plan over the verified rules reaches the goal yet.

The explorer's goal-first strategy (``strategy="direct"``) asks before every test whether the
goal can already be reached with what the memory verified; a goal search that finds nothing
spends its whole budget (on lvl_12, about half a second per round). :func:`goal_out_of_reach`
answers most of those rounds without a search, by one flood fill over the cells that could
*ever* be stood on under the verified rules, wherever the crates go:

- cells that are walkable now (floor, open doors, colours verified passable);
- cells of a colour some verified rule can take away or move: a pushable colour (the crate
  moves off its cell), a colour walking into picks up or opens (for any carried object), a
  colour a verified push turns into something else, removes or slides onto, a door colour a
  verified button rule opens.

Every other colour (one the memory knows nothing about walking into, or verified to block and
changed by no verified rule) is a wall for good in the believed world, since planning over
verified rules never walks into an unknown colour (that is a test). The believed world's moves
only ever make cells of the first two kinds walkable, so if the flood from the agent touches no
goal cell, no plan the search could find exists (sound: it never hides a plan). Cost: one
breadth-first flood over the grid.
"""

from __future__ import annotations

from escagent.memory.knowledge import Knowledge
from escagent.vocab import GOAL_COLOUR

from .believed import CODE, FLOOR, VANISHED, Belief, Model, colour


def changeable_colours(k: Knowledge) -> set[str]:
    """Colours whose cells some verified rule can make walkable (see the module docstring)."""
    out = set(k.pushable)
    out |= {c for (c, _), what in k.walks.items() if what != "blocked"}
    for (_, target, _), push in k.pushes.items():
        if target is not None and (push.moved or push.target_becomes or push.target_disappears):
            out.add(target)  # slides onto it, removes it or turns it into something else
    for doors in (*k.press.values(), *k.press_last.values()):
        out |= doors
    return out


def goal_out_of_reach(model: Model, b: Belief) -> bool:
    """Whether no sequence of verified interactions can bring the agent to a goal cell."""
    goal = CODE[GOAL_COLOUR]
    targets = {i for i in range(len(b.cells)) if goal in (b.cells[i], b.under[i])}
    if not targets:
        return True
    ever = changeable_colours(model.k)
    walkable = model.walkable

    def open_cell(i: int) -> bool:
        code = b.cells[i]
        if code == FLOOR or code >= VANISHED or walkable[code]:
            return True
        return colour(code) in ever

    steps = model.geo.step
    seen = {b.agent}
    todo = [b.agent]
    while todo:
        cur = todo.pop()
        for table in steps:
            nxt = table[cur]
            if nxt < 0 or nxt in seen:
                continue
            if nxt in targets:
                return False
            if open_cell(nxt):
                seen.add(nxt)
                todo.append(nxt)
    return True
