"""Admissible lower bounds for the oracle: distances to the goal in a relaxed EscGridEnv.

The relaxed world keeps the agent's pose and turning, and two milestones that only ever switch on:

* ``K`` - a key at hand, in three grades: 0 none; 1 some crate is a key crate; 2 the agent carries
  a key (or a key crate has opened a door once). Live key doors are enterable at grade 2 (nothing
  is used up). Walking into a live key gives grade 2; from grade 0 a push into a live key two cells
  ahead (a crate absorbing it) gives 1; from grade 1 a push into a live key door two cells ahead (a
  key crate opening it) gives 2.
* ``P`` - "a button door is open": any button door bit is open (hidden ones too). Every button
  door is enterable while ``P`` holds. ``P`` switches on by a forward move whose cell two ahead is
  a button (a crate pushed onto it).

Everything else that is not a wall is enterable (crates are walked through, as if pushed away).
Each real step maps to a relaxed step of the same cost (or to nothing) while the relaxed milestones
stay at least the real ones, so the relaxed distance never exceeds the real remaining cost; a
milestone switching off in reality never makes the relaxed distance from there smaller, so the
bound is also consistent. Tables depend on which keys and key doors are still there, and are
computed per such pair on demand.
"""

from __future__ import annotations

from .simulator import BUTTON, DOOR, WALL, World

INF = 1 << 30

#: (K, P) layers in the order they are computed (each needs the layers it can switch into).
_LAYERS: tuple[tuple[int, int], ...] = ((2, 1), (2, 0), (1, 1), (1, 0), (0, 1), (0, 0))


def grade(carrying: int, key_crates: int) -> int:
    """The ``K`` grade of a real state."""
    return 2 if carrying else (1 if key_crates else 0)


def relaxed_tables(world: World, keys: int, key_doors: int) -> dict[tuple[int, int], list[int]]:
    """Per layer (K, P): the relaxed distance from every pose to a goal cell."""
    n_cells = world.width * world.height
    static = world.static
    live_key = [False] * n_cells
    for i, cell in enumerate(world.key_cells):
        if keys >> i & 1:
            live_key[cell] = True
    live_door = [False] * n_cells
    for i, cell in enumerate(world.key_door_cells):
        if key_doors >> i & 1:
            live_door[cell] = True
    has_buttons = world.button_mask != 0
    ahead1, ahead2 = world.ahead1, world.ahead2
    tables: dict[tuple[int, int], list[int]] = {}
    for k, p in _LAYERS:

        def enterable(c: int, k: int = k, p: int = p) -> bool:
            code = static[c]
            if code == WALL:
                return False
            if code == DOOR and not p:
                return False
            return not (live_door[c] and k < 2)

        n = n_cells * 4
        dist = [INF] * n
        preds: list[list[int]] = [[] for _ in range(n)]
        for pose in range(n):
            cell, d = pose >> 2, pose & 3
            if world.goal_mask >> cell & 1:
                dist[pose] = 0
                continue
            best = INF
            preds[(cell << 2) | ((d + 1) & 3)].append(pose)
            preds[(cell << 2) | ((d + 3) & 3)].append(pose)
            c1 = ahead1[pose]
            if c1 < 0:
                continue
            c2 = ahead2[pose]
            moved = (c1 << 2) | d
            if enterable(c1):
                if live_key[c1] and k < 2:
                    best = min(best, 1 + tables[(2, p)][moved])
                else:
                    preds[moved].append(pose)
            if k < 2 and c2 >= 0 and static[c1] != WALL:
                if k == 0 and live_key[c2]:
                    best = min(best, 1 + tables[(1, p)][pose])  # a crate absorbs the key
                if k == 1 and live_door[c2]:
                    best = min(best, 1 + tables[(2, p)][pose])  # a key crate opens the door
            if not p and has_buttons and c2 >= 0 and static[c2] == BUTTON and enterable(c1):
                best = min(best, 1 + tables[(k, 1)][moved])  # a crate onto the button
            dist[pose] = best
        tables[(k, p)] = _settle(dist, preds)
    return tables


def _settle(dist: list[int], preds: list[list[int]]) -> list[int]:
    """Unit-cost shortest distances given initial values (Dial's buckets)."""
    finite = [v for v in dist if v < INF]
    if not finite:
        return dist
    buckets: dict[int, list[int]] = {}
    for pose, v in enumerate(dist):
        if v < INF:
            buckets.setdefault(v, []).append(pose)
    level = min(finite)
    while buckets:
        frontier = buckets.pop(level, None)
        if frontier is not None:
            nxt = level + 1
            for pose in frontier:
                if dist[pose] != level:
                    continue
                for q in preds[pose]:
                    if dist[q] > nxt:
                        dist[q] = nxt
                        buckets.setdefault(nxt, []).append(q)
        level += 1
    return dist
