"""Which test the explorer runs next: heuristics over the believed world (:mod:`.believed`).

The situations the believed world could offer and no verified rule predicts
(:func:`possible_situations`) are ranked into classes (:class:`TestOrder`); each round the
cheapest plan to a test of the best class that can be reached is searched for, guided by a
relaxed distance and pruned of states whose crates can no longer reach every button.

Test order (the explorer's only prior knowledge): things that can be used up come last, so that a
level's only key is not spent before the door was tried without it. Order: empty-handed walks and
pushes; pushing a crate off a button (only where it can be pushed back); walking into yellow;
pushing into yellow; walks while carrying something (into another yellow first); pushes into
crates while carrying; pushes into cyan; pushes of purple crates into anything else; pushes
while carrying into anything else, where the same push empty-handed is unknown too (a picked-up
key cannot be put down, so they may be all that is left). A test that
may make a key crate prefers a crate that can still be moved. It never pushes a crate onto the
goal, and walks into the goal only to finish.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from escagent.vocab import (
    BUTTON_COLOUR,
    CRATE_COLOURS,
    GOAL_COLOUR,
    KEY_COLOUR,
    KEY_CRATE_COLOUR,
    KEY_DOOR_COLOUR,
)

from .believed import (
    CODE,
    VANISHED,
    Belief,
    Found,
    Model,
    Move,
    Press,
    Push,
    Release,
    SearchStats,
    Situation,
    Walk,
    colour,
    search,
)
from .keyguard import absorbs_key, key_opens_here, only_key
from .keyguard import mobility as _mobility
from .reachable import unreachable
from .spoil import CrateGuard, pushable_to

#: Test classes, in the order they are tried (see the module docstring).
PLAIN, RELEASE, PICKUP, ABSORB, CARRY_INTO_PICKUP, CARRY_WALK, TRANSFER = range(7)
KEY_DOOR_PUSH, KEY_CRATE_PUSH, CARRY_PUSH = 7, 8, 9
#: With the key guard (:class:`TestOrder`'s ``key_guard``): a crate pushed into the level's only
#: key, asked after everything else.
KEY_LOSS = 10
#: Classes whose test may turn the pushed crate into a key crate, and the extra cost per blocked
#: way of moving that crate afterwards (a key crate that cannot move opens nothing).
_MAKES_KEY_CRATE = frozenset({ABSORB, TRANSFER})
_STUCK_COST = 30
#: How often a test that showed nothing is asked again elsewhere (:meth:`TestOrder.showed_nothing`).
VOID_RETRIES = 3


class TestOrder:
    """The explorer's fixed test order, and the situations it gave up on for this episode.

    Args:
        max_expansions: search budget per test plan (believed states expanded); the final plan to
            the goal gets four times as much.
        key_guard: where the belief holds a single key, the agent carries none and the
            memory verified that the key opens a colour present, a push into that key
            empty-handed (the key may be absorbed into the crate, the way a key
            crate is made) is asked after every other class (:data:`KEY_LOSS`,
            :mod:`.keyguard`). Off for the survey (its order is the thesis-level check), on for
            ``direct``'s fallback.
    """

    __test__ = False  # not a pytest class

    def __init__(self, max_expansions: int = 3000, key_guard: bool = False) -> None:
        self.max_expansions = max_expansions
        self.key_guard = key_guard
        self.tried: set[Situation] = set()
        #: Situations a complete search proved out of reach, with the verified rules of that
        #: proof (see :meth:`readmit`).
        self.unreached: dict[Situation, frozenset[Any]] = {}
        #: (situation, belief key, move) instances not to plan (e.g. found unsafe).
        self.banned: set[tuple[Situation, tuple[bytes, bytes, int, str | None], Move]] = set()
        #: (situation, cells, move) instances that were run and showed nothing (see
        #: :meth:`showed_nothing`).
        self.void: set[tuple[Situation, bytes, Move]] = set()

    def next_test(self, model: Model, belief: Belief) -> Found | None:
        """The nearest test of the best class that can be reached; situations a search finds
        out of reach, or :func:`~.reachable.unreachable` proves so, are dropped for this
        episode (a class is searched unless every one of its situations is proved
        unreachable, so the plan found is the one the search finds without the proof)."""
        situations = possible_situations(model, belief)
        wanted = {k: r for k in situations if (r := self.rank(model, k)) is not None}
        if self.key_guard and only_key(belief) >= 0 and key_opens_here(model, belief):
            wanted = {k: KEY_LOSS if absorbs_key(k) else r for k, r in wanted.items()}
        hopeless = unreachable(model.k, belief, wanted)
        prune = _either(_dead_crates(model, belief), guard := CrateGuard.of(model, belief))
        for cls in sorted(set(wanted.values())):
            keys = {k for k, r in wanted.items() if r == cls}
            if keys <= hopeless:  # its search would spend its whole budget and find nothing
                continue

            def rank(
                key: Situation, b: Belief, m: Move, keys: set[Situation] = keys, cls: int = cls
            ) -> tuple[int, int] | None:
                if key not in keys or (self.banned and (key, b.key(), m) in self.banned):
                    return None
                if self.void and (key, b.cells, m) in self.void:
                    return None
                if isinstance(key, Release) and not _reversible(model, b, m):
                    return None
                if guard is not None and not guard.test_ok(key, b, m):
                    return None
                if cls in _MAKES_KEY_CRATE:
                    return cls, _STUCK_COST * (2 - min(2, _mobility(model, b, m.cell)))
                return cls, 0

            stats = SearchStats()
            found = search(
                model,
                belief,
                rank,
                prune=prune,
                heuristic=_test_heuristic(model, belief, keys),
                max_expansions=self.max_expansions,
                stats=stats,
            )
            if found is not None:
                return found
            if stats.exhausted:  # out of reach with what is verified now, maybe not later
                self.unreached.update(dict.fromkeys(keys, model.k.rules))
            else:
                self.tried |= keys  # out of budget: given up for this episode
        return None

    def showed_nothing(
        self, model: Model, key: Situation, before: Belief, move: Move, after: Belief
    ) -> bool:
        """After the walk or push test ``key`` was run at ``move`` from ``before``: when
        nothing changed (``after`` has the same cells) and ``model`` (the memory after it)
        still cannot predict the situation (walking into a crate at the grid's edge: nothing
        moves, and the memory learns nothing), the test is wanted again elsewhere, that
        instance never again, up to :data:`VOID_RETRIES` times per situation; whether it was."""
        if not isinstance(key, Walk | Push) or after.cells != before.cells:
            return False
        if not _unpredicted(model, key):
            return False
        if sum(v[0] == key for v in self.void) >= VOID_RETRIES:
            return False
        self.tried.discard(key)
        self.void.add((key, before.cells, move))
        return True

    def readmit(self, model: Model) -> bool:
        """Ask again for the situations proved out of reach with fewer verified rules than
        ``model`` has (what was learned since may open a way to them); whether there were any.
        The explorer calls this only when neither a test nor the goal is left, so an episode
        that finds its way is the same as without it."""
        stale = self.stale(model)
        for s in stale:
            del self.unreached[s]
        return bool(stale)

    def stale(self, model: Model) -> list[Situation]:
        """The situations proved out of reach with fewer verified rules than ``model`` has."""
        return [s for s, rules in self.unreached.items() if rules != model.k.rules]

    def goal_plan(
        self, model: Model, belief: Belief, quick: bool = False, budget: int | None = None
    ) -> Found | None:
        """The cheapest plan found to the goal over predicted interactions only (``quick``: with
        a test search's budget instead of four times as much; ``budget``: with that one)."""
        if budget is None:
            budget = self.max_expansions * (1 if quick else 4)
        return search(
            model,
            belief,
            _no_test,
            goal=True,
            heuristic=goal_distance(model, belief),
            max_expansions=budget,
        )

    def rank(self, model: Model, key: Situation) -> int | None:
        """The class of a test situation (lower first; None: never tested)."""
        if key in self.tried or key in self.unreached:
            return None
        return _RANKS[type(key)](model, key)


def _unpredicted(model: Model, key: Situation) -> bool:
    """Whether no verified rule predicts ``key``."""
    k = model.k
    if isinstance(key, Walk):
        return k.walk(key.target, key.carrying) is None
    if isinstance(key, Push):
        return key.mover not in k.pushable or k.push(key.mover, key.target, key.carrying) is None
    if isinstance(key, Press):
        return not k.doors_on_press(key.mover, key.button, True)
    return not k.doors_on_release(key.mover, key.button)


def _no_test(key: Situation, b: Belief, m: Move) -> tuple[int, int] | None:
    return None


def _rank_walk(model: Model, key: Walk) -> int | None:
    if key.target == GOAL_COLOUR:
        return None
    if key.carrying is not None:
        seconds = model.k.walk(key.target, None) == "picked_up"
        return CARRY_INTO_PICKUP if seconds else CARRY_WALK
    return PICKUP if key.target == KEY_COLOUR else PLAIN


def _rank_push(model: Model, key: Push) -> int | None:
    target = key.target
    if target == GOAL_COLOUR:
        return None
    if key.carrying is not None:
        if target in model.k.pushable or target in CRATE_COLOURS:
            return TRANSFER
        # the empty-handed push is unknown too: carrying may be all that is left (a key
        # picked up cannot be put down), so it is asked last
        return CARRY_PUSH if model.k.push(key.mover, target, None) is None else None
    if target == KEY_COLOUR:
        return ABSORB
    if target == KEY_DOOR_COLOUR:
        return KEY_DOOR_PUSH
    return KEY_CRATE_PUSH if key.mover == KEY_CRATE_COLOUR else PLAIN


_RANKS: dict[type, Callable[[Model, Any], int | None]] = {
    Walk: _rank_walk,
    Push: _rank_push,
    Press: lambda model, key: PLAIN,
    Release: lambda model, key: RELEASE,
}


def possible_situations(model: Model, b: Belief) -> set[Situation]:
    """Untested situations the believed world could offer: walks into the colours present and
    pushes of the pushable ones into each (also carrying what can be picked up), and the button
    situations. Colours known rules can create (``becomes``) count as present."""
    k = model.k
    present: set[str] = {c for c in map(colour, set(b.cells)) if c is not None}
    vanished = any(c >= VANISHED for c in b.cells)
    for rule in k.rules:
        present |= {c for c in (rule.becomes, rule.target_becomes) if c}
    carried = {c for (c, s), what in k.walks.items() if what == "picked_up"} & present
    if b.carrying is not None:
        carried.add(b.carrying)
    states: list[str | None] = [None, *sorted(carried)]
    keys: set[Situation] = set()
    for c in present:
        for s in states:
            if k.walk(c, s) is None:
                keys.add(Walk(c, s))
    for x in present & k.pushable:
        for t in [None, *present]:
            for s in states:
                if k.push(x, t, s) is None:
                    keys.add(Push(x, t, s))
        if BUTTON_COLOUR in present | ({colour(c) for c in set(b.under)} - {None}):
            if not k.doors_on_press(x, BUTTON_COLOUR, True):
                keys.add(Press(x, BUTTON_COLOUR))
            known_press = k.doors_on_press(x, BUTTON_COLOUR, True)
            if (vanished or known_press) and not k.doors_on_release(x, BUTTON_COLOUR):
                keys.add(Release(x, BUTTON_COLOUR))
    return keys


def passable_test(model: Model, belief: Belief) -> Any:
    width, cells, walkable = model.geo.width, belief.cells, model.walkable

    def ok(x: int, y: int) -> bool:
        return walkable[cells[y * width + x]]

    return ok


def _reversible(model: Model, b: Belief, m: Move) -> bool:
    """Pushing a crate off a button at ``m``: can it be pushed straight back afterwards?"""
    dest = model.geo.step[m.d][m.cell]
    back = model.geo.step[m.d][dest] if dest >= 0 else -1
    if dest < 0 or back < 0 or not model.walkable[b.cells[back]]:
        return False
    cells = bytearray(b.cells)
    cells[m.cell], cells[dest] = b.under[m.cell], b.cells[m.cell]
    after = Belief(bytes(cells), b.under, m.cell, b.carrying)
    return bool(model.region(after) >> (8 * back) & 1)


def _static_obstacle(model: Model, code: int) -> bool:
    """A cell that stops agents and crates for good, as far as the memory knows: a colour that
    blocks an empty-handed agent, is not pushed, no carried object is known to open, and that no
    known button rule makes vanish."""
    c = colour(code)
    k = model.k
    if c is None or c in k.pushable or k.walk(c, None) != "blocked":
        return False
    if any(what == "opened" for (col, _), what in k.walks.items() if col == c):
        return False
    return not any(c in doors for doors in (*k.press.values(), *k.press_last.values()))


def _distance_to(model: Model, start: Belief, cells: set[int]) -> list[int]:
    """Moves from every cell to the nearest of ``cells`` over cells that are not static
    obstacles (a relaxed distance, for heuristics)."""
    n = len(start.cells)
    far = 4 * n
    dist = [far] * n
    for c in cells:
        dist[c] = 0
    todo = list(cells)
    steps = model.geo.step
    blocked = [_static_obstacle(model, start.cells[i]) for i in range(n)]
    while todo:
        nxt: list[int] = []
        for cur in todo:
            for table in steps:
                c = table[cur]
                if c >= 0 and dist[c] == far and not blocked[c]:
                    dist[c] = dist[cur] + 1
                    nxt.append(c)
        todo = nxt
    return dist


def _test_heuristic(model: Model, start: Belief, keys: set[Situation]) -> Any:
    """Distance from the agent to the nearest cell the wanted tests are about (the walked-into
    colour, the push target, the button), minus one, doubled (weighted A*: a near-cheapest test
    found fast)."""
    wanted: set[str] = set()
    for key in keys:
        if isinstance(key, Walk) or (isinstance(key, Push) and key.target is not None):
            wanted.add(str(key.target))
        elif isinstance(key, Press | Release):
            wanted.add(key.button)
    codes = {CODE[c] for c in wanted}
    cells = {
        i for i in range(len(start.cells)) if start.cells[i] in codes or start.under[i] in codes
    }
    if not cells:
        return None
    dist = _distance_to(model, start, cells)

    def h(b: Belief) -> int:
        return 2 * max(0, dist[b.agent] - 1)

    return h


def _either(dead: Any, guard: CrateGuard | None) -> Any:
    """One prune from the dead-crate test and the guard's (either may be absent)."""
    if guard is None:
        return dead
    if dead is None:
        return guard.spoiled
    return lambda b: dead(b) or guard.spoiled(b)


def _dead_crates(model: Model, start: Belief) -> Any:
    """A pruning test: True when fewer crates stand where they could still reach a button than
    there are buttons (reverse pushes from every button over non-obstacle cells)."""
    pink = CODE[BUTTON_COLOUR]
    buttons = [i for i in range(len(start.cells)) if pink in (start.cells[i], start.under[i])]
    if not buttons or not model.k.pushable:
        return None
    free = [not _static_obstacle(model, start.cells[i]) for i in range(len(start.cells))]
    live = pushable_to(model, buttons, free)
    live_mask = sum(1 << (8 * i) for i in live)
    need = len(buttons)

    def prune(b: Belief) -> bool:
        alive = model.mask(b.cells, model.crate_table) & live_mask
        return alive.bit_count() < need

    return prune


def goal_distance(model: Model, start: Belief) -> Any:
    """Relaxed distance to the goal colour (only static obstacles block), doubled: a weighted
    A* heuristic for the final plan."""
    goal = CODE[GOAL_COLOUR]
    cells = {i for i in range(len(start.cells)) if goal in (start.cells[i], start.under[i])}
    dist = _distance_to(model, start, cells)

    def h(b: Belief) -> int:
        return 2 * dist[b.agent]

    return h
