"""Shortest turn/forward paths over a believed world.

The planner of a closed-loop agent does not know the true dynamics; it knows which cells it believes
it can enter. :func:`plan_path` finds a shortest sequence of environment actions (0 turn left,
1 turn right, 2 forward) from an agent pose to a target cell over such a belief, by breadth-first
search on (x, y, direction). Used by the ``skills`` action interface and by the explorer agent.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from escagent.vocab import DIRECTION_VECTORS

Pose = tuple[int, int, int]
Pos = tuple[int, int]


@dataclass(frozen=True)
class PathResult:
    """A path (``actions``) or the reason there is none."""

    actions: list[int] | None
    reason: str = ""
    end: Pose | None = None

    @property
    def ok(self) -> bool:
        return self.actions is not None


def plan_path(
    start: Pose,
    targets: Iterable[Pos],
    passable: Callable[[int, int], bool],
    width: int,
    height: int,
    *,
    face: int | None = None,
    enter_last: bool = True,
) -> PathResult:
    """Shortest actions from ``start`` until the agent stands on one of ``targets``.

    ``passable(x, y)`` says whether the agent may step onto a cell on the way; the target itself
    is entered even when it is not believed passable (a probe) if ``enter_last``. With
    ``enter_last=False`` the path ends on a cell *next to* a target, facing it. ``face``: also end
    facing this direction.
    """
    goals = set(targets)
    if not goals:
        return PathResult(None, "no target cell")
    frontier: deque[Pose] = deque([start])
    parent: dict[Pose, tuple[Pose, int] | None] = {start: None}
    while frontier:
        pose = frontier.popleft()
        if _done(pose, goals, face, enter_last):
            return PathResult(_unwind(parent, pose), end=pose)
        x, y, d = pose
        dx, dy = DIRECTION_VECTORS[d]
        nx, ny = x + dx, y + dy
        # right before left: a half turn comes out as right, right (the thesis' convention)
        steps: list[tuple[Pose, int]] = [((x, y, (d + 1) % 4), 1), ((x, y, (d - 1) % 4), 0)]
        inside = 0 <= nx < width and 0 <= ny < height
        if inside and (passable(nx, ny) or (enter_last and (nx, ny) in goals)):
            steps.append(((nx, ny, d), 2))
        for nxt, action in steps:
            if nxt not in parent:
                parent[nxt] = (pose, action)
                frontier.append(nxt)
    where = ", ".join(f"({x},{y})" for x, y in sorted(goals)[:4])
    return PathResult(None, f"no known-passable path to {where}")


def _done(pose: Pose, goals: set[Pos], face: int | None, enter_last: bool) -> bool:
    x, y, d = pose
    if face is not None and d != face:
        return False
    if enter_last:
        return (x, y) in goals
    dx, dy = DIRECTION_VECTORS[d]
    return (x + dx, y + dy) in goals


def _unwind(parent: dict[Pose, tuple[Pose, int] | None], pose: Pose) -> list[int]:
    actions: list[int] = []
    link = parent[pose]
    while link is not None:
        prev, action = link
        actions.append(action)
        link = parent[prev]
    return actions[::-1]


def turns_to_face(direction: int, target: int) -> list[int]:
    """The shortest turn actions from ``direction`` to ``target`` (two rights for a half turn)."""
    delta = (target - direction) % 4
    return {0: [], 1: [1], 2: [1, 1], 3: [0]}[delta]


def avoiding(blocked: Iterable[Pos]) -> Callable[[int, int], bool]:
    """A ``passable`` predicate for :func:`plan_path` from a set of blocked cells (everything
    else in the grid is passable), for callers that track obstacles rather than colours."""
    cells = frozenset(blocked)
    return lambda x, y: (x, y) not in cells
