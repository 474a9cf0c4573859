"""The oracle's search: shortest action sequences over the simulator's exact dynamics.

The public entry points are in :mod:`.oracle`. What the search does:

1. **Bit-parallel breadth-first search.** A search state is (object configuration, agent pose).
   For each configuration the poses reached at the current depth are one Python integer with a bit
   per pose (cell * 4 + direction), so turning and walking - the bulk of all moves - advance every
   pose of a configuration at once with a few shifts and masks. Only the poses that face an object
   (a crate, a key, a key door) go through the scalar successor
   :func:`escagent.planning.simulator.forward`, which is what makes the plan exact: every object
   interaction is the simulator's, and walking is the simulator's rule for passable cells.
2. **An admissible bound.** :mod:`.relaxed` gives, per configuration, a lower bound on the steps
   left (walls are walls, crates are walked through, key doors need "a key at hand", button doors
   "a pressed button"). A state reached at depth ``t`` is dropped when ``t + bound > B``; no path
   of length <= ``B`` passes through it, so a search with ``B >= C*`` still finds the shortest
   plan ``C*``. ``B`` grows from the start's bound until a plan turns up (four steps at a time;
   after eight bounds that decided nothing it gallops and bisects to the first bound that decides,
   the same bound); when a search drops nothing and finds nothing, the level is unsolvable. No
   dead-crate or relevance pruning.
3. **An honest fallback.** If one bounded search touches more than ``max_configs`` object
   configurations, beam searches (only ``beam`` configurations kept per depth, once in each order
   of :data:`BEAM_ORDERS`, the shortest plan kept) give a plan flagged ``optimal=False`` together
   with the proven ``lower_bound``. With the defaults this happens on lvl_13a and lvl_13b only
   (every other built-in level is proven optimal in well under a second). ``prove`` then settles
   the plan with one exact search at its length minus one.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .relaxed import grade, relaxed_tables
from .simulator import BUTTON, EMPTY, FALSE_WALL, GOAL, WALL, State, World, forward

_INF = 1 << 30
#: Exact-search budget (object configurations touched by one bounded search; lvl_12 needs ~4,000).
DEFAULT_MAX_CONFIGS = 20_000
#: Width of the fallback beam search (configurations kept per depth).
DEFAULT_BEAM = 3000
#: Bounds :meth:`Search.solve` searches in turn before it bisects for the first deciding one.
LINEAR_BOUNDS = 8


class _Budget(Exception):
    """The exact search touched more configurations than allowed."""


#: Public name of the budget exception :meth:`Search.bounded` raises past ``max_configs``.
BudgetExceeded = _Budget


@dataclass
class Plan:
    """A shortest plan, or why there is none (``actions`` None)."""

    actions: list[int] | None
    seconds: float = 0.0
    configurations: int = 0  # object configurations touched by the last search
    bound: int = 0  # the last depth bound searched
    reason: str = ""  # why there is no plan, or why it is not proven optimal
    optimal: bool = True  # False: a beam search's plan, no shorter than ``lower_bound``
    lower_bound: int = 0  # no plan is shorter than this

    @property
    def steps(self) -> int | None:
        return None if self.actions is None else len(self.actions)

    @property
    def solved(self) -> bool:
        return self.actions is not None


@dataclass
class _Masks:
    """Per-world pose masks for the bit-parallel moves."""

    n_poses: int
    shift: tuple[int, ...]  # per direction: the pose-index offset of one step forward
    can_move: tuple[int, ...]  # per direction: poses of that direction with a cell in front
    keep_l: int  # poses a left turn moves one bit down (directions 1..3)
    wrap_l: int  # direction 0 poses (a left turn makes them direction 3)
    keep_r: int
    wrap_r: int
    spread: tuple[int, ...]  # per cell: its four pose bits
    walk_static: int  # poses on static cells the agent walks on (empty, false wall, button, goal)
    goal: int  # poses on goal cells
    h: list[int]  # per pose: the relaxed distance to a goal cell
    h_le: list[int] = field(default_factory=list)  # h_le[k]: poses with h <= k


def _masks(world: World) -> _Masks:
    n_cells = world.width * world.height
    n = n_cells * 4
    dirs = [sum(1 << (c * 4 + d) for c in range(n_cells)) for d in range(4)]
    can_move = tuple(
        sum(1 << (c * 4 + d) for c in range(n_cells) if world.ahead1[c * 4 + d] >= 0)
        for d in range(4)
    )
    spread = tuple(0b1111 << (4 * c) for c in range(n_cells))
    walk = sum(
        spread[c] for c in range(n_cells) if world.static[c] in (EMPTY, FALSE_WALL, BUTTON, GOAL)
    )
    goal = sum(spread[c] for c in range(n_cells) if world.static[c] == GOAL)
    h = _relaxed_distances(world)
    finite = [v for v in h if v < _INF]
    top = max(finite) if finite else 0
    h_le: list[int] = []
    acc = [0] * (top + 1)
    for p, v in enumerate(h):
        if v <= top:
            acc[v] |= 1 << p
    run = 0
    for k in range(top + 1):
        run |= acc[k]
        h_le.append(run)
    w4 = 4 * world.width
    return _Masks(
        n_poses=n,
        shift=(4, w4, -4, -w4),
        can_move=can_move,
        keep_l=dirs[1] | dirs[2] | dirs[3],
        wrap_l=dirs[0],
        keep_r=dirs[0] | dirs[1] | dirs[2],
        wrap_r=dirs[3],
        spread=spread,
        walk_static=walk,
        goal=goal,
        h=h,
        h_le=h_le,
    )


def _relaxed_distances(world: World) -> list[int]:
    """Backward breadth-first search from the goal cells over poses, walls the only obstacles."""
    n = world.width * world.height * 4
    h = [_INF] * n
    queue: deque[int] = deque()
    for cell in range(world.width * world.height):
        if world.goal_mask >> cell & 1:
            for d in range(4):
                h[cell * 4 + d] = 0
                queue.append(cell * 4 + d)
    while queue:
        p = queue.popleft()
        cell, d = p >> 2, p & 3
        nxt = h[p] + 1
        behind = world.ahead1[(cell << 2) | ((d + 2) & 3)]
        preds = [(cell << 2) | ((d + 1) & 3), (cell << 2) | ((d + 3) & 3)]
        if behind >= 0 and world.static[behind] != WALL:
            preds.append((behind << 2) | d)
        for q in preds:
            if h[q] > nxt:
                h[q] = nxt
                queue.append(q)
    return h


@dataclass(frozen=True)
class _Bound:
    """One relaxed distance table as masks: ``le[k]`` holds the poses with bound <= k."""

    h: list[int]
    le: list[int]
    finite: int

    @classmethod
    def of(cls, h: list[int]) -> _Bound:
        finite_values = [v for v in h if v < _INF]
        top = max(finite_values) if finite_values else 0
        acc = [0] * (top + 1)
        for p, v in enumerate(h):
            if v <= top:
                acc[v] |= 1 << p
        le: list[int] = []
        run = 0
        for k in range(top + 1):
            run |= acc[k]
            le.append(run)
        return cls(h, le, run)

    def allow(self, slack: int) -> int:
        if slack < 0:
            return 0
        return self.le[min(slack, len(self.le) - 1)]


def _same_layout(a: World, b: World) -> bool:
    """Whether two worlds differ at most in their inert interactions (the relaxation ignores
    them: it stays admissible when an interaction is switched off)."""
    return all(
        getattr(a, f.name) == getattr(b, f.name) for f in dataclasses.fields(a) if f.name != "inert"
    )


def _bits(mask: int, limit: int) -> list[int]:
    """Up to ``limit`` set bit indices of ``mask``, lowest first."""
    out: list[int] = []
    while mask and len(out) < limit:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


class Search:
    """One world's oracle: masks built once, one bounded breadth-first search per bound."""

    def __init__(self, world: World, *, tables_from: Search | None = None) -> None:
        """``tables_from``: a search of the same layout (its world differs at most in ``inert``)
        whose masks and relaxed tables this one reuses (they depend on the layout only)."""
        self.world = world
        # configurations are interned: one hash per new tuple, then small integer ids
        self._ids: dict[tuple[int, ...], int] = {}
        self._cfgs: list[tuple[int, ...]] = []
        self._walk: list[int] = []  # per id: poses the agent may walk onto
        self._facing: list[int] = []  # per id: poses facing an object
        self._bnd: list[_Bound] = []  # per id: the admissible bound
        self._bounds: dict[tuple[int, int, int, int], _Bound] = {}
        self._tables: dict[tuple[int, int], dict[tuple[int, int], list[int]]] = {}
        if tables_from is None:
            self.m = _masks(world)
            return
        if not _same_layout(tables_from.world, world):
            raise ValueError("tables_from: a search of another layout")
        self.m, self._bounds, self._tables = tables_from.m, tables_from._bounds, tables_from._tables

    def bound_of(self, cfg: tuple[int, ...]) -> _Bound:
        """The admissible bound of a configuration (see :mod:`.relaxed`), shared by every
        configuration with the same keys, key doors and milestones."""
        carry, _, kc, keys, kd, doors = cfg
        key = (keys, kd, grade(carry, kc), int(doors != 0))
        got = self._bounds.get(key)
        if got is None:
            tables = self._tables.get((keys, kd))
            if tables is None:
                tables = relaxed_tables(self.world, keys, kd)
                self._tables[(keys, kd)] = tables
            got = _Bound.of(tables[key[2:]])
            self._bounds[key] = got
        return got

    def h(self, state: State) -> int:
        """The admissible bound of ``state`` (``_INF``: provably no plan)."""
        return self.bound_of(state[1:]).h[state[0]]

    def intern(self, cfg: tuple[int, ...]) -> int:
        """The id of a configuration, computing its walk and facing masks and bound once."""
        got = self._ids.get(cfg)
        if got is not None:
            return got
        w, m = self.world, self.m
        _, crates, _, keys, kd, doors = cfg
        objects = 0
        c = crates
        while c:
            low = c & -c
            objects |= m.spread[low.bit_length() - 1]
            c ^= low
        for i, cell in enumerate(w.key_cells):
            if keys >> i & 1:
                objects |= m.spread[cell]
        for i, cell in enumerate(w.key_door_cells):
            if kd >> i & 1:
                objects |= m.spread[cell]
        open_doors = 0
        for i, cell in enumerate(w.door_cells):
            if doors >> i & 1:
                open_doors |= m.spread[cell]
        facing = 0
        for d in range(4):
            s = m.shift[d]
            facing |= ((objects >> s) if s > 0 else (objects << -s)) & m.can_move[d]
        ident = len(self._cfgs)
        self._ids[cfg] = ident
        self._cfgs.append(cfg)
        self._walk.append((m.walk_static | open_doors) & ~objects)
        self._facing.append(facing)
        self._bnd.append(self.bound_of(cfg))
        return ident

    def bounded(
        self,
        state: State,
        bound: int,
        beam: int | None = None,
        max_configs: int | None = None,
        order: str = "progress",
    ) -> tuple[list[int] | None, bool, int]:
        """Shortest plan of length <= ``bound``; (plan or None, whether anything was dropped,
        configurations touched). With ``beam``, only the ``beam`` configurations first in
        ``order`` (a key of :data:`BEAM_ORDERS`) are kept per depth."""
        m, w = self.m, self.world
        p0 = state[0]
        if self.h(state) > bound:
            return None, self.h(state) < _INF, 0
        start = self.intern(state[1:])
        cfgs, walks, facings, bnds, intern = (
            self._cfgs,
            self._walk,
            self._facing,
            self._bnd,
            self.intern,
        )
        seen: dict[int, int] = {start: 1 << p0}
        layers: list[dict[int, int]] = [{start: 1 << p0}]
        parents: dict[tuple[int, int], tuple[int, int]] = {}
        dropped = False
        shift, can_move = m.shift, m.can_move
        keep_l, wrap_l, keep_r, wrap_r, goal = m.keep_l, m.wrap_l, m.keep_r, m.wrap_r, m.goal
        fronts = layers[0]
        for t in range(bound + 1):
            for ident, poses in fronts.items():
                if poses & goal:
                    p = (poses & goal).bit_length() - 1
                    return self._unwind(layers, parents, ident, p, t), dropped, len(seen)
            if t == bound:
                break
            slack = bound - t - 1
            nxt: dict[int, int] = {}
            for ident, poses in fronts.items():
                bnd = bnds[ident]
                allow = bnd.allow(slack)
                new = ((poses & keep_l) >> 1) | ((poses & wrap_l) << 3)
                new |= ((poses & keep_r) << 1) | ((poses & wrap_r) >> 3)
                walk = walks[ident]
                for d in range(4):
                    s = shift[d]
                    go = poses & can_move[d]
                    if go:
                        new |= ((go << s) if s > 0 else (go >> -s)) & walk
                new &= ~seen[ident]
                if new & ~allow:
                    dropped = dropped or bool(new & bnd.finite & ~allow)
                    new &= allow
                if new:
                    seen[ident] |= new
                    nxt[ident] = nxt.get(ident, 0) | new
                act = poses & facings[ident]
                if not act:
                    continue
                cfg = cfgs[ident]
                while act:
                    low = act & -act
                    act ^= low
                    p = low.bit_length() - 1
                    succ = forward(w, (p, *cfg))  # type: ignore[arg-type]
                    p2 = succ[0]
                    if succ[1:] == cfg:
                        if p2 == p:
                            continue  # blocked
                        other = ident
                    else:
                        other = intern(succ[1:])
                    bit = 1 << p2
                    bnd2 = bnds[other]
                    if not bnd2.allow(slack) & bit:
                        dropped = dropped or bool(bnd2.finite & bit)
                        continue
                    had = seen.get(other, 0)
                    if had & bit:
                        continue
                    seen[other] = had | bit
                    nxt[other] = nxt.get(other, 0) | bit
                    parents[(other, p2)] = (ident, p)
            if not nxt:
                break
            if max_configs is not None and len(seen) > max_configs:
                raise _Budget
            if beam is not None and len(nxt) > beam:
                dropped = True
                rank = BEAM_ORDERS[order]
                nxt = dict(sorted(nxt.items(), key=lambda item: rank(self, item))[:beam])
            layers.append(nxt)
            fronts = nxt
        return None, dropped, len(seen)

    def _first_decided(
        self, state: State, bounds: list[int], max_configs: int
    ) -> tuple[int, tuple[list[int] | None, bool, int] | None]:
        """The first bound of ``bounds`` (increasing) at which the exact search decides: finds a
        plan, searches every reachable state, or exceeds ``max_configs`` (then the outcome is
        None); past the last bound, the last bound and its undecided outcome.

        The same answer as searching each bound in turn, faster when many bounds decide nothing
        (a level unsolvable within its step limit): whether a bound decides is monotone in the
        bound (a larger bound prunes a subset: every state is reached no later, every layer holds
        more configurations), so after :data:`LINEAR_BOUNDS` bounds in turn it gallops (1, 2, 4, ...
        bounds ahead) and bisects the last gap. A search that covers every reachable state settles
        it at once (no plan at any bound; the bound reported is that search's, which may lie past
        the first bound at which the bounds in turn would have stopped)."""

        def search(bound: int) -> tuple[list[int] | None, bool, int] | None:
            try:
                return self.bounded(state, bound, max_configs=max_configs)
            except _Budget:
                return None

        def decided(got: tuple[list[int] | None, bool, int] | None) -> bool:
            return got is None or got[0] is not None or not got[1]

        def exhausted(got: tuple[list[int] | None, bool, int] | None) -> bool:
            return got is not None and got[0] is None and not got[1]

        for bound in bounds[:LINEAR_BOUNDS]:
            got = search(bound)
            if decided(got) or bound == bounds[-1]:
                return bound, got
        lo, step, last = LINEAR_BOUNDS, 1, len(bounds) - 1
        while True:  # galloping: every bound before bounds[lo] decides nothing
            hi = min(lo + step - 1, last)
            got = search(bounds[hi])
            if exhausted(got):  # unsolvable: every bound from here on searches the same states
                return bounds[hi], got
            if decided(got):
                break
            if hi == last:
                return bounds[hi], got
            lo, step = hi + 1, step * 2
        while lo < hi:  # bisection: bounds[hi] decides, none before bounds[lo] does
            mid = (lo + hi) // 2
            at = search(bounds[mid])
            if exhausted(at):
                return bounds[mid], at
            if decided(at):
                hi, got = mid, at
            else:
                lo = mid + 1
        return bounds[hi], got

    def _advance(self, ident: int) -> int:
        """How far a configuration has come (larger is further): key doors used up, buttons
        pressed, key crates made (at most three count), a key carried."""
        carry, crates, kc, _, kd, _ = self._cfgs[ident]
        pressed = (crates & self.world.button_mask).bit_count()
        gone = len(self.world.key_door_cells) - kd.bit_count()
        return 3 * gone + 2 * pressed + min(kc.bit_count(), 3) + carry

    def _unwind(
        self,
        layers: list[dict[int, int]],
        parents: dict[tuple[int, int], tuple[int, int]],
        cfg: int,
        p: int,
        depth: int,
    ) -> list[int]:
        """Walk back from the goal through the stored layers, one predecessor per depth."""
        w = self.world
        actions: list[int] = []
        for t in range(depth, 0, -1):
            prev = layers[t - 1]
            parent = parents.get((cfg, p))
            if parent is not None and prev.get(parent[0], 0) >> parent[1] & 1:
                cfg, p = parent
                actions.append(2)
                continue
            poses = prev.get(cfg, 0)
            cell, d = p >> 2, p & 3
            behind = w.ahead1[(cell << 2) | ((d + 2) & 3)]
            options = [
                ((cell << 2) | ((d + 3) & 3), 1),  # was facing one step anticlockwise: turned right
                ((cell << 2) | ((d + 1) & 3), 0),
            ]
            if behind >= 0 and self._walk[cfg] >> p & 1:  # walked in from behind
                options.append(((behind << 2) | d, 2))
            for q, action in options:
                if poses >> q & 1:
                    p = q
                    actions.append(action)
                    break
            else:  # pragma: no cover - the layers always hold a predecessor
                raise RuntimeError(f"oracle: no predecessor at depth {t}")
        actions.reverse()
        return actions

    def solve(
        self,
        state: State,
        *,
        step_limit: int | None = None,
        max_configs: int = DEFAULT_MAX_CONFIGS,
        beam: int = DEFAULT_BEAM,
        grow: int = 4,
        prove: bool = False,
    ) -> Plan:
        """The shortest plan from ``state``: exact bounded searches with a growing bound; if one
        touches more than ``max_configs`` object configurations, a beam search of width ``beam``
        gives a plan that is flagged ``optimal=False`` with the proven ``lower_bound``. With
        ``prove``, one exact search without budget at the beam plan's length minus one then
        settles it (minutes and gigabytes on the largest levels)."""
        started = time.perf_counter()
        limit = self.world.max_steps if step_limit is None else step_limit

        def done(actions: list[int] | None, **kw: Any) -> Plan:
            return Plan(actions, seconds=time.perf_counter() - started, **kw)

        if not self.world.has_goal:
            return done(None, reason="the level has no goal cell")
        if self.world.is_goal(state):
            return done([])
        if self.m.h[state[0]] >= _INF:
            return done(None, reason="walls cut the agent off from every goal cell")
        h0 = bound = self.h(state)
        if bound >= _INF:
            return done(
                None,
                reason=(
                    "no action sequence reaches the goal: even walking through every crate, the "
                    "doors between the agent and the goal cannot be opened"
                ),
            )
        if bound > limit:
            return done(None, reason=f"every path needs more than {limit} steps", lower_bound=bound)
        bounds = [*range(h0, limit, grow), limit]
        bound, outcome = self._first_decided(state, bounds, max_configs)
        if outcome is not None:
            actions, dropped, configs = outcome
            if actions is not None:
                return done(actions, configurations=configs, bound=bound, lower_bound=len(actions))
            if not dropped:
                return done(
                    None,
                    configurations=configs,
                    bound=bound,
                    reason="no action sequence reaches the goal (every reachable state searched)",
                )
            return done(
                None,
                configurations=configs,
                bound=bound,
                lower_bound=bound + 1,
                reason=f"no plan within the step limit of {limit}",
            )
        lower = bound - grow + 1 if bound - grow >= h0 else h0
        actions, configs, order = None, 0, ""
        for name in BEAM_ORDERS:  # each order within the best plan so far (minus one step)
            cap = limit if actions is None else len(actions) - 1
            found, _, touched = self.bounded(state, cap, beam=beam, order=name)
            configs = max(configs, touched)
            if found is not None:
                actions, order = found, name
        if prove:
            ub = len(actions) if actions is not None else limit + 1
            shorter, dropped, configs = self.bounded(state, ub - 1)
            if shorter is not None:  # the bound is at least the optimum: this is the optimum
                return done(shorter, configurations=configs, bound=ub - 1, lower_bound=len(shorter))
            if actions is not None:
                return done(actions, configurations=configs, bound=ub - 1, lower_bound=ub)
            return done(
                None,
                configurations=configs,
                bound=ub - 1,
                lower_bound=ub,
                reason=(
                    "no action sequence reaches the goal (every reachable state searched)"
                    if not dropped
                    else f"no plan within the step limit of {limit}"
                ),
            )
        if actions is None:
            return done(
                None,
                configurations=configs,
                bound=bound,
                lower_bound=lower,
                optimal=False,
                reason=(
                    f"the exact search exceeded {max_configs} configurations and the beam searches "
                    f"(width {beam}, orders {', '.join(BEAM_ORDERS)}) found no plan"
                ),
            )
        return done(
            actions,
            configurations=configs,
            bound=bound,
            lower_bound=max(lower, 0),
            optimal=False,
            reason=(
                f"not proven optimal: the exact search exceeded {max_configs} configurations at "
                f"bound {bound}; a beam search (width {beam}, order {order!r}) found this plan; no "
                f"plan is shorter than {lower} steps"
            ),
        )


def _by_progress(search: Search, item: tuple[int, int]) -> tuple[int, ...]:
    """Most advanced first, then nearest to the goal through walls only (among 8 poses)."""
    ident, poses = item
    nearest = min(search.m.h[p] for p in _bits(poses, 8))
    return (-search._advance(ident), nearest)


def _by_estimate(search: Search, item: tuple[int, int]) -> tuple[int, ...]:
    """Smallest admissible bound (among 64 poses) first, with advance weighed in (two steps per
    point), so that configurations which made progress but wandered off are not all lost."""
    ident, poses = item
    bound = search._bnd[ident].h
    nearest = min(bound[p] for p in _bits(poses, 64))
    return (nearest - 2 * search._advance(ident), nearest)


#: Orders the fallback beam search keeps configurations in (it runs once per order and keeps the
#: shortest plan). Measured on lvl_13a at width 3,000: "progress" finds 57 steps, "estimate" 55
#: (a width of 100,000 finds no shorter plan); on lvl_13b both find the optimal 52.
BEAM_ORDERS: dict[str, Callable[[Search, tuple[int, int]], tuple[int, ...]]] = {
    "progress": _by_progress,
    "estimate": _by_estimate,
}
