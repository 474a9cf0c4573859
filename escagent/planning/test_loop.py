"""The explorer's decision loop: the next test, else the goal, readmitting tests proved out of
reach once the memory knows more.

Every planner that chooses tests with a :class:`~escagent.planning.probes.TestOrder` (the
explorer agent, the ``explorer`` training expert, the discovery agent's advice) ends a round the
same way: when its proposer finds no test, the goal is planned over what is verified; when the
order had dropped tests as out of reach under fewer verified rules than are known now, a quick
look for the goal comes first, and failing that those tests are readmitted and the proposer asked
again. One function, so that the three cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Callable

from .believed import Belief, Found, Model
from .probes import TestOrder

#: A test proposer: the next plan to a test (or, for the seeker, to the goal), or None.
Proposer = Callable[[Model, Belief], Found | None]


def next_plan(
    order: TestOrder, model: Model, belief: Belief, propose: Proposer, quick_goal: bool = True
) -> Found | None:
    """The proposer's plan; the goal once no test is left; with neither, the tests ``order``
    found out of reach before the memory knew what it knows now are readmitted and the
    proposer is asked again (the loop ends: each readmission empties the stale set).
    ``quick_goal=False`` skips the quick goal look before a readmission, for a proposer that
    looked for the goal itself this round (the explorer's ``direct``)."""
    while True:
        found = propose(model, belief)
        if found is not None:
            return found
        if not order.stale(model):
            return order.goal_plan(model, belief)
        if quick_goal:  # what was learned may open the goal
            goal = order.goal_plan(model, belief, quick=True)
            if goal is not None:
                return goal
        order.readmit(model)
