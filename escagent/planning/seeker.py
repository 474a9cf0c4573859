"""Goal-directed experiments: plan to the goal under the favourable hypothesis, test only what the
plan depends on, the most informative test per step first, and never a test that could make the
level unsolvable while a safe one exists.

Each round (:meth:`Seeker.next`):

1. A goal plan over :class:`~escagent.planning.hypotheses.Hypothetical` (open situations
   predicted by their favourable hypothesis, each costing ``test_cost`` extra; a plan over
   verified rules alone is found by the same search and needs no test). The situations it
   assumes are the only tests worth running: no cheaper plan depends on any other.
2. Among them, the test with the most information per step (bits from
   :func:`~escagent.planning.hypotheses.information` over the steps of the cheapest reachable
   instance of the situation, on any object: a spare crate serves as well as the needed one) whose
   outcomes are all safe (:func:`~escagent.planning.hypotheses.fatal_outcomes`). An instance found
   unsafe is banned for the episode and the round replans; the plan's own first test comes with
   its prefix, so the environment's events verify or refute the hypothesis on the way.
3. None of that: ``None`` (the caller falls back to the fixed test order,
   :class:`~escagent.planning.probes.TestOrder`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .believed import (
    Belief,
    Found,
    Geometry,
    Model,
    Move,
    SearchStats,
    Situation,
    search,
)
from .hypotheses import (
    door_colours,
    fatal_outcomes,
    favourable_world,
    information,
    unknown_colours,
)
from .probes import (
    TestOrder,
    _dead_crates,
    _either,
    _test_heuristic,
    goal_distance,
    possible_situations,
)
from .spoil import CrateGuard


@dataclass
class Choice:
    """What the seeker decided, for the record: the test, why, and what was ruled unsafe."""

    found: Found
    bits: float = 0.0
    relevant: list[str] = field(default_factory=list)
    unsafe: list[str] = field(default_factory=list)


BeliefKey = tuple[bytes, bytes, int, str | None]


class Seeker:
    """Goal-directed, safe, informative test selection (see the module docstring).

    Args:
        plan_budget: search budget of the hypothetical goal plan (out of it: the caller's
            fixed order takes over this round).
        test_budget: search budget for the cheapest instance of one relevant test.
        test_cost: extra cost per assumed interaction in the hypothetical goal plan.
        safety_budget: search budget per outcome of the safety check.
        max_bans: unsafe instances to ban per round before giving up on the round.
    """

    def __init__(
        self,
        plan_budget: int = 800,
        test_budget: int = 300,
        test_cost: int = 4,
        safety_budget: int = 300,
        max_bans: int = 4,
    ) -> None:
        self.plan_budget = plan_budget
        self.test_budget = test_budget
        self.test_cost = test_cost
        self.safety_budget = safety_budget
        self.max_bans = max_bans
        self.banned: set[tuple[Situation, BeliefKey, Move]] = set()
        self.unsafe_seen: list[str] = []
        #: The last fallback returned a test found unsafe: no safe one was left.
        self.last_resort = False

    def next(self, geo: Geometry, model: Model, belief: Belief) -> Choice | None:
        """The next plan: to the goal, or to the best safe test a goal plan depends on."""
        open_situations = possible_situations(model, belief)
        doors = door_colours(model, belief)
        unsafe: list[str] = []
        not_assumed: set[Situation] = set()
        guard = CrateGuard.of(model, belief)  # the fixed order's crate guard, on these tests too
        for _ in range(self.max_bans + 1):
            hplan = None
            for pushy in (set(), unknown_colours(model.k, belief)):  # walked through, or pushed
                world = favourable_world(
                    geo, model.k, belief, doors, None, pushy, self.test_cost, self.banned
                )
                world.not_assumed = not_assumed
                stats = SearchStats()
                hplan = search(
                    world,
                    belief,
                    _no_test,
                    goal=True,
                    prune=_either(_dead_crates(world.assumed, belief), guard),
                    heuristic=goal_distance(world, belief),
                    max_expansions=self.plan_budget,
                    stats=stats,
                )
                if hplan is not None or not stats.exhausted:
                    break  # found, or out of budget: pushing unknown colours would cost more
            if hplan is None:
                return None
            relevant = list(dict.fromkeys(s for s in hplan.assumed if s is not None))
            if not relevant:
                return Choice(hplan)  # predicted without tests after all
            choice = self._best_test(model, belief, hplan, relevant, open_situations, doors)
            if choice is None:
                not_assumed |= set(relevant)  # none reachable now: plan without them
                continue
            found, bits, first = choice
            pre = found.predicted[-2] if len(found.predicted) > 1 else belief
            assert found.key is not None and pre is not None
            spoils = guard is not None and not guard.test_ok(found.key, pre, found.moves[-1])
            if spoils or fatal_outcomes(
                model, pre, found.moves[-1], found.key, self.safety_budget, belief
            ):
                self.banned.add((found.key, pre.key(), found.moves[-1]))
                not_assumed.add(found.key)  # plan around it this round (a spare may test it)
                unsafe.append(found.key.text)
                self.unsafe_seen.append(found.key.text)
                continue
            if first:
                found = _through_next_test(hplan, len(found.moves))
            return Choice(found, bits, [s.text for s in relevant], unsafe)
        return None

    def fallback(self, order: TestOrder, model: Model, belief: Belief) -> Found | None:
        """The fixed test order's next test, skipping instances with a fatal outcome while a
        safe one is left (an unsafe test is run only when nothing else is)."""
        first_unsafe: Found | None = None
        self.last_resort = False
        saved, tried = set(order.banned), set(order.tried)
        order.banned |= self.banned
        try:
            for _ in range(3 * self.max_bans):
                found = order.next_test(model, belief)
                if found is None or found.key is None:
                    break
                pre = found.predicted[-2] if len(found.predicted) > 1 else belief
                assert pre is not None
                if not fatal_outcomes(
                    model, pre, found.moves[-1], found.key, self.safety_budget, belief
                ):
                    return found
                self.unsafe_seen.append(found.key.text)
                first_unsafe = first_unsafe or found
                order.banned.add((found.key, pre.key(), found.moves[-1]))
        finally:
            # the order drops classes it finds out of reach; with instances banned that says
            # nothing about the next round
            order.banned, order.tried = saved, tried
        self.last_resort = first_unsafe is not None
        return first_unsafe

    def _best_test(
        self,
        model: Model,
        belief: Belief,
        hplan: Found,
        relevant: list[Situation],
        open_situations: set[Situation],
        doors: set[str],
    ) -> tuple[Found, float, bool] | None:
        """The relevant test with the most bits per step over its cheapest safe-so-far instance;
        the hypothetical plan's own first test is a candidate with its prefix."""
        candidates: list[tuple[float, int, Found, float]] = []  # (-bits/step, order, plan, bits)
        first = _prefix_to_first_test(model.geo, belief, hplan)
        if first is not None and first.key is not None:
            bits = information(model.k, first.key, doors)
            candidates.append((-bits / max(1, first.cost), 0, first, bits))
        prune = _dead_crates(model, belief)
        for i, s in enumerate(relevant, start=1):
            wanted = {s}

            def rank(
                key: Situation, b: Belief, m: Move, wanted: set[Situation] = wanted
            ) -> tuple[int, int] | None:
                if key not in wanted or (key, b.key(), m) in self.banned:
                    return None
                return 0, 0

            found = search(
                model,
                belief,
                rank,
                prune=prune,
                heuristic=_test_heuristic(model, belief, wanted),
                max_expansions=self.test_budget,
            )
            if found is None:
                continue
            bits = information(model.k, s, doors)
            candidates.append((-bits / max(1, found.cost), i, found, bits))
        if not candidates:
            return None
        candidates.sort(key=lambda c: (c[0], c[1]))
        _, order, found, bits = candidates[0]
        return found, bits, order == 0


def _prefix_to_first_test(geo: Geometry, start: Belief, plan: Found) -> Found | None:
    """The plan cut at its first assumed move: verified moves, then that test (its cost: the
    estimated steps, walks by Manhattan distance as in the search)."""
    w = geo.width
    cost, at = 0, start.agent
    for i, (s, move) in enumerate(zip(plan.assumed, plan.moves, strict=True)):
        a = move.approach
        cost += abs(a % w - at % w) + abs(a // w - at // w) + 1
        if s is not None:
            predicted: list[Belief | None] = [*plan.predicted[:i], None]
            return Found(plan.moves[: i + 1], predicted, s, 0, cost)
        after = plan.predicted[i]
        at = after.agent if after is not None else move.cell
    return None


def _through_next_test(plan: Found, start: int) -> Found:
    """The hypothetical plan from its first (checked) test on, through its verified moves, up to
    the next test (whose safety is checked in its own round): the environment verifies or
    refutes the assumed move on the way (execution stops at the first surprise)."""
    end = len(plan.moves)
    for i in range(start, len(plan.moves)):
        s = plan.assumed[i]
        if s is not None:  # the next test: its safety is checked in its own round
            end = i
            break
    first = plan.assumed[start - 1]
    goal = end == len(plan.moves) and plan.goal
    predicted = list(plan.predicted[:end])
    return Found(plan.moves[:end], predicted, first, 0, plan.cost, goal, list(plan.assumed[:end]))


def _no_test(key: Situation, b: Belief, m: Move) -> tuple[int, int] | None:
    return None
