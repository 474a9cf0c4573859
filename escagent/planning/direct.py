"""Goal first: the explorer's ``direct`` strategy (issue 13's goal-directed explorer, made cheap).

Each round (:meth:`Direct.next`), before any test of the fixed order
(:class:`~escagent.planning.probes.TestOrder`):

1. **The goal, if the verified rules reach it.** A goal search over verified rules with a small
   budget (``goal_check`` states), skipped when :func:`~.goalreach.goal_out_of_reach` proves
   with one flood fill that no such plan exists. Testing stops as soon as the goal is in
   reach: nothing no plan needs is tested (the survey, ``strategy="survey"``, keeps testing
   everything, for full recall).
2. **A plan under the favourable hypothesis, if it is no dearer.** A goal search over the
   favourable world (:func:`~.hypotheses.favourable_world`: every open situation takes the
   outcome that helps most, an unknown colour walked into empty-handed may also be picked up,
   each assumed move costs ``test_cost`` more). When it is no dearer than the verified plan
   (walking steps by shortest paths, :func:`walking_steps`), or there is none, the plan is
   executed up to and through its first assumed move, if that test is safe, and on to the next
   assumed move: the environment's events verify or refute the hypothesis on the way, a
   surprise replans. When the plan found assumes nothing (the verified plan itself), a *tie
   search* looks once more, with assumed moves free, walks costed by shortest paths
   (``Hypothetical.exact_walks``) and the relaxed distance itself as heuristic (admissible),
   for a plan through a test that is no dearer either: lvl_5 along the curriculum, where the
   walk through the brown ring and the key route both cost 16 by straight lines and the weighted
   search never looked at the key route (14 steps against 19), and a tie goes to the plan that
   also teaches the memory something.
3. Otherwise the caller runs the fixed order's next test (with its crate guard).

**Safety of a hypothetical test** (:func:`~.keyguard.key_wedged`, then :func:`quick_safe`,
then :func:`~.hypotheses.fatal_outcomes` only where the cheap check cannot tell): a test that
may spend the level's only key into a crate the agent could then push along fewer than two
lines is unsafe (the outcome search, bounded, cannot tell that lvl_12's corner crate beside the
frame, made the key crate, leaves the door shut for good); a walk into a
colour that cannot be a crate, or a crate pressed onto a button, is safe; a walk into a
colour that may be a crate and a push into the floor are simulated with the outcome that
moves the crate one cell, and are safe when the crate guard (:mod:`.spoil`) keeps its crates
and the crate can still be pushed along some line afterwards (a walk into a crate against the
grid's edge or the frame colour moves nothing); every other test (a push into another colour, a
walk that may push a crate into one, a crate pushed off a button, a crate left stuck) gets the
bounded outcome search of the seeker. An instance found unsafe is banned for the episode and
the round asks for another plan. Cost per round: one flood fill, a goal search of
``goal_check`` states, one or two of ``plan_budget`` states (the second with unknown colours
pushed, when the first world has no plan at all) and, rarely, an outcome search.
"""

from __future__ import annotations

from collections.abc import Callable

from escagent.vocab import BUTTON_COLOUR, WALL_COLOUR

from .believed import (
    CODE,
    FLOOR,
    Belief,
    Found,
    Model,
    Move,
    Press,
    Push,
    SearchStats,
    Situation,
    Walk,
)
from .believed import search as believed_search
from .goalreach import goal_out_of_reach
from .hypotheses import door_colours, fatal_outcomes, favourable_world, unknown_colours
from .keyguard import key_wedged
from .keyguard import mobility as _mobility
from .probes import TestOrder, _dead_crates, _either, goal_distance
from .seeker import _no_test, _prefix_to_first_test, _through_next_test
from .spoil import CrateGuard

BeliefKey = tuple[bytes, bytes, int, str | None]
Instance = tuple[Situation, BeliefKey, Move]


class Direct:
    """The goal-first decisions of one episode (see the module docstring).

    Args:
        goal_check: search budget of the per-round goal plan over verified rules.
        plan_budget: search budget of the goal plan under the favourable hypothesis.
        test_cost: extra cost per assumed move in that plan.
        safety_budget: search budget per outcome where the outcome search runs.
        max_bans: unsafe instances to ban per round before leaving the round to the fixed order.
    """

    def __init__(
        self,
        goal_check: int = 100,
        plan_budget: int = 100,
        test_cost: int = 1,
        safety_budget: int = 100,
        max_bans: int = 2,
    ) -> None:
        self.goal_check = goal_check
        self.plan_budget = plan_budget
        self.test_cost = test_cost
        self.safety_budget = safety_budget
        self.max_bans = max_bans
        self.banned: set[Instance] = set()
        #: Test instances run already (a second time: banned, it showed what it could).
        self.done: set[Instance] = set()
        self.unsafe_seen: list[str] = []
        #: Why the last plan was chosen (for the turn record).
        self.note = ""

    def next(self, order: TestOrder, model: Model, belief: Belief) -> Found | None:
        """The goal plan, or a hypothetical goal plan through its first safe test, or None
        (the caller's fixed order decides)."""
        self.note = ""
        verified = None
        if not goal_out_of_reach(model, belief):
            verified = order.goal_plan(model, belief, budget=self.goal_check)
        guard = CrateGuard.of(model, belief)
        for _ in range(self.max_bans + 1):
            hplan = self._favourable(model, belief, guard, self.test_cost)
            if hplan is not None and not any(hplan.assumed) and self.test_cost:
                # the verified plan itself: is a plan through a test as cheap by its walk?
                hplan = self._favourable(model, belief, guard, 0)
            if hplan is None or not any(hplan.assumed):
                break
            if verified is not None and self._cost(model, belief, hplan) > self._cost(
                model, belief, verified
            ):
                break
            first = _prefix_to_first_test(model.geo, belief, hplan)
            assert first is not None and first.key is not None
            pre = first.predicted[-2] if len(first.predicted) > 1 else belief
            assert pre is not None
            instance = (first.key, pre.key(), first.moves[-1])
            if instance in self.done:
                self.banned.add(instance)  # run there already: ask elsewhere
                continue
            if not self._safe(model, guard, belief, pre, first.moves[-1], first.key):
                self.banned.add(instance)
                self.unsafe_seen.append(first.key.text)
                continue
            self.done.add(instance)
            tests = dict.fromkeys(s.text for s in hplan.assumed if s is not None)
            self.note = "plan needs " + ", ".join(tests)
            return _through_next_test(hplan, len(first.moves))
        return verified

    def _cost(self, model: Model, start: Belief, plan: Found) -> int:
        """The plan's walking steps (shortest paths over the cells walkable in each predicted
        state, not the search's straight-line estimate) plus ``test_cost`` per assumed move."""
        return walking_steps(model, start, plan) + self.test_cost * sum(
            s is not None for s in plan.assumed
        )

    def _favourable(
        self, model: Model, belief: Belief, guard: CrateGuard | None, test_cost: int
    ) -> Found | None:
        """The cheapest goal plan found in the favourable world (unknown colours walked
        through or picked up; where that world has no plan at all, pushed)."""
        doors = door_colours(model, belief)
        for pushy in (set(), unknown_colours(model.k, belief)):
            world = favourable_world(
                model.geo, model.k, belief, doors, None, pushy, test_cost, self.banned, True
            )
            world.exact_walks = not test_cost
            heuristic = goal_distance(world, belief)
            if not test_cost:  # looking for a tie: the relaxed distance itself (admissible)
                heuristic = _halved(heuristic)
            stats = SearchStats()
            found = believed_search(
                world,
                belief,
                _no_test,
                goal=True,
                prune=_either(_dead_crates(world.assumed, belief), guard),
                heuristic=heuristic,
                max_expansions=self.plan_budget,
                stats=stats,
            )
            if found is not None or not stats.exhausted:
                return found
        return None

    def _safe(
        self,
        model: Model,
        guard: CrateGuard | None,
        start: Belief,
        pre: Belief,
        move: Move,
        key: Situation,
    ) -> bool:
        if key_wedged(model, key, pre, move):
            return False  # the only key may end in a crate pushed along one line at most
        if quick_safe(model, guard, pre, move, key):
            return True
        return not fatal_outcomes(model, pre, move, key, self.safety_budget, start, strict=False)


def _halved(h: Callable[[Belief], int]) -> Callable[[Belief], int]:
    return lambda b: h(b) // 2


def quick_safe(model: Model, guard: CrateGuard | None, b: Belief, m: Move, key: Situation) -> bool:
    """Whether the test ``key`` at ``m`` from ``b`` is safe by the cheap criterion of the module
    docstring (False: it cannot tell, the outcome search decides)."""
    if isinstance(key, Press):
        return True
    if isinstance(key, Walk):
        may_be_crate = key.target in model.k.pushable or model.k.walk(key.target, None) is None
        if not may_be_crate:
            return True
    elif not isinstance(key, Push):
        return False  # a crate pushed off a button
    elif key.target == BUTTON_COLOUR:
        return True  # onto the button: it stays live, and can be pushed on
    elif key.target is not None:
        return False
    if guard is not None and not guard.test_ok(key, b, m):
        return False
    dest = model.geo.step[m.d][m.cell]
    if dest < 0 or b.cells[dest] == CODE[WALL_COLOUR]:
        return isinstance(key, Walk)  # against the edge or the frame the crate cannot move
    if b.cells[dest] != FLOOR:
        return False  # pushed into another colour: it may take it, change or be lost
    cells = bytearray(b.cells)
    cells[dest], cells[m.cell] = cells[m.cell], b.under[m.cell]
    after = Belief(bytes(cells), b.under, m.cell, b.carrying)
    return _mobility(model, after, dest) > 0


def walking_steps(model: Model, start: Belief, plan: Found) -> int:
    """Moves the agent walks for ``plan``: from where it stands to each interaction's approach
    cell over the cells walkable in the state before it (breadth-first), plus one per
    interaction; an approach no path reaches counts its straight-line distance."""
    total, b = 0, start
    steps, w = model.geo.step, model.geo.width
    for move, after in zip(plan.moves, plan.predicted, strict=True):
        walk = model.walkable
        dist = {b.agent: 0}
        todo = [b.agent]
        while todo and move.approach not in dist:
            nxt = []
            for cur in todo:
                for table in steps:
                    c = table[cur]
                    if c >= 0 and c not in dist and walk[b.cells[c]]:
                        dist[c] = dist[cur] + 1
                        nxt.append(c)
            todo = nxt
        far = abs(move.approach % w - b.agent % w) + abs(move.approach // w - b.agent // w)
        total += dist.get(move.approach, far) + 1
        if after is None:
            break
        b = after
    return total
