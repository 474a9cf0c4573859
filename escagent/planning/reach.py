"""Reachability without depth: does any action sequence, however long, reach a goal cell?

The generator's necessity proofs ask whether a level with one mechanic made inert is unsolvable:
every reachable state must be searched. :meth:`~.search.Search.bounded` does it layer by layer
(a configuration's poses advance one step per layer, so a configuration is visited once per depth
it is active at); here each configuration is visited once per region the agent enters it in.

Turning is free of obstacles, so the agent reaches every facing of a cell it reaches: the poses of
a configuration are a set of *cells*, closed under walking onto the cells the configuration lets
the agent walk on (shifts and masks to a fixpoint). Every object interaction (a cell of the region
facing a crate, key or key door) goes through :func:`~.simulator.forward`, the oracle's exact
successor, and cells whose admissible bound is infinite are never entered, as in the search, so
the states reached are a superset of what any bounded search reaches: "no goal here" proves that
no plan exists at any bound.
"""

from __future__ import annotations

from dataclasses import dataclass

from .search import BudgetExceeded, Search, _Bound
from .simulator import BUTTON, EMPTY, FALSE_WALL, GOAL, State, forward


@dataclass(frozen=True)
class _CellMasks:
    """One world's cell masks: per direction, the cells with a cell in front, and the shift."""

    can_move: tuple[int, ...]
    shift: tuple[int, ...]
    walk_static: int
    goal: int


def _cell_masks(search: Search) -> _CellMasks:
    w = search.world
    n = w.width * w.height
    can_move = tuple(sum(1 << c for c in range(n) if w.ahead1[c * 4 + d] >= 0) for d in range(4))
    walk = sum(1 << c for c in range(n) if w.static[c] in (EMPTY, FALSE_WALL, BUTTON, GOAL))
    return _CellMasks(can_move, (1, w.width, -1, -w.width), walk, w.goal_mask)


def _ahead(mask: int, s: int) -> int:
    return (mask << s) if s > 0 else (mask >> -s)


def reaches_goal(search: Search, state: State, max_configs: int | None = None) -> tuple[bool, int]:
    """Whether some action sequence takes ``state`` to a goal cell in ``search``'s world, and the
    object configurations reached (every reachable one when no goal is); past ``max_configs``
    configurations, :class:`~.search.BudgetExceeded` as in the bounded search."""
    w = search.world
    cm = _cell_masks(search)
    can_move, shift, goal = cm.can_move, cm.shift, cm.goal
    if search.h(state) >= 1 << 30:
        return False, 0
    c0 = state[0] >> 2
    if goal >> c0 & 1:
        return True, 1
    allowed: dict[int, int] = {}  # id(bound) -> cells with a finite bound

    def allow_of(bound: _Bound) -> int:
        got = allowed.get(id(bound))
        if got is None:
            fin, cells, c = bound.finite, 0, 0
            while fin:
                if fin & 0b1111:
                    cells |= 1 << c
                fin >>= 4
                c += 1
            allowed[id(bound)] = got = cells
        return got

    masks: dict[int, tuple[int, int, tuple[int, ...]]] = {}  # id -> (walk, allow, facing per dir)

    def masks_of(ident: int) -> tuple[int, int, tuple[int, ...]]:
        got = masks.get(ident)
        if got is None:
            _, crates, _, keys, kd, doors = search._cfgs[ident]
            objects = crates
            for i, cell in enumerate(w.key_cells):
                if keys >> i & 1:
                    objects |= 1 << cell
            for i, cell in enumerate(w.key_door_cells):
                if kd >> i & 1:
                    objects |= 1 << cell
            open_doors = 0
            for i, cell in enumerate(w.door_cells):
                if doors >> i & 1:
                    open_doors |= 1 << cell
            facing = tuple(_ahead(objects, -shift[d]) & can_move[d] for d in range(4))
            walk = (cm.walk_static | open_doors) & ~objects
            got = (walk, allow_of(search._bnd[ident]), facing)
            masks[ident] = got
        return got

    start = search.intern(state[1:])
    seen: dict[int, int] = {start: 1 << c0}
    pending: dict[int, int] = {start: 1 << c0}
    while pending:
        ident, fresh = pending.popitem()
        walk, allow, facing = masks_of(ident)
        reach = seen[ident]
        added = frontier = fresh
        while frontier:
            new = 0
            for d in range(4):
                go = frontier & can_move[d]
                if go:
                    new |= _ahead(go, shift[d])
            new &= walk & allow & ~reach
            reach |= new
            added |= new
            frontier = new
        seen[ident] = reach
        if added & goal:
            return True, len(seen)
        cfg = search._cfgs[ident]
        for d in range(4):
            act = added & facing[d]
            while act:
                low = act & -act
                act ^= low
                p = ((low.bit_length() - 1) << 2) | d
                succ = forward(w, (p, *cfg))  # type: ignore[arg-type]
                c2 = succ[0] >> 2
                other = ident if succ[1:] == cfg else search.intern(succ[1:])
                bit = 1 << c2
                had = seen.get(other, 0)
                if had & bit or not masks_of(other)[1] & bit:
                    continue
                if bit & goal:
                    return True, len(seen) + (other not in seen)
                seen[other] = had | bit
                pending[other] = pending.get(other, 0) | bit
                if max_configs is not None and len(seen) > max_configs:
                    raise BudgetExceeded
    return False, len(seen)


__all__ = ["reaches_goal"]
