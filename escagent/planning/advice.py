"""The explorer's next safe test from the current state, as advice for an LLM planner.

The discovery agent's planner is an LLM; the explorer (``escagent.agents.explorer``) is the
LLM-free agent that tests systematically. An :class:`Advisor` asks the explorer's own criteria
what it would do from the state the LLM is in, over the memory's verified rules:

* the test: :class:`~.probes.TestOrder`'s fixed order (empty-handed walks and pushes first, what
  can be used up last), whose search skips instances the crate guard of :mod:`.spoil` rejects
  (a crate pushed where fewer crates could still reach the buttons than there are buttons) and
  prunes states with dead crates;
* its safety: the seeker's criterion, :func:`~.hypotheses.fatal_outcomes` (some outcome the rule
  vocabulary allows leaves no plan to the goal even in the favourable world). A test found unsafe
  is banned for the episode and the next one asked for, as
  :meth:`~.seeker.Seeker.fallback` does; only when every test left is unsafe is the first of
  them named, as the explorer's last resort, and marked so;
* no test left: the goal plan over verified rules, through the loop of :mod:`.test_loop`.

Also listed: the tests one interaction away that the crate guard rejects. Every sentence names
cells by colour and position, the situation tested and the outcomes the vocabulary allows.

Cost: the test search is cheap (the order remembers for the episode what it proved out of reach);
the safety check is one bounded goal search per allowed outcome, so ``safety_budget`` (default
30 believed states, a tenth of the seeker's) sets the cost, and a search that runs out of budget
counts as "maybe solvable" (a smaller budget proves fewer outcomes fatal on large levels, never
more). While the agent follows the advised plan (its state is one the plan predicted, the
memory unchanged) the rest of that plan is the advice again and nothing is searched.
Measured per turn: ``benchmarks/discovery_advice.py``. The choice is the survey's order, not the
seeker's goal-directed one (:class:`~.seeker.Seeker`), whose hypothetical goal plan costs a few
hundred ms per decision on lvl_12: too much for a hint given every turn.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any

from escagent.memory.knowledge import Knowledge
from escagent.memory.rules import Rule, parse_rule
from escagent.types import Blocked, Event, Snapshot
from escagent.vocab import DIRECTION_NAMES, GOAL_COLOUR

from .believed import Belief, Found, Geometry, Model, Move, Press, Push, Release, Situation, Walk
from .believed import colour as colour_of
from .follow import menu_option, plan_states, resume_at
from .hypotheses import door_colours, fatal_outcomes, hypotheses, information
from .menu import Menu
from .probes import TestOrder
from .spoil import CrateGuard
from .test_loop import next_plan

BeliefKey = tuple[bytes, bytes, int, str | None]
Instance = tuple[Situation, BeliefKey, Move]
#: How many outcomes of a test are listed by name.
SHOWN_OUTCOMES = 4
#: How :meth:`Advice.plan_text` names the menu option (read back by :func:`advised_option`).
_OPTION = re.compile(r"Menu option (\d+) (?:does that first interaction|is the first step)")


@dataclass(frozen=True)
class Unsafe:
    """A test instance the advice rules out, and why (for the prompt)."""

    test: str  # the situation's record text ("push orange brown floor")
    words: str  # the interaction in words, with positions
    reason: str


@dataclass(frozen=True)
class Advice:
    """What the explorer would do from here.

    ``kind``: ``test`` (a safe test), ``last_resort`` (every test left was found unsafe: the
    first of them), ``goal`` (no test left; the verified rules reach the goal) or ``none``.
    ``first``: the plan's first interaction (what to do now), with ``first_words``.
    """

    kind: str
    test: str | None = None
    test_words: str = ""
    why: str = ""
    first: Move | None = None
    first_words: str = ""
    interactions: int = 0
    unsafe: tuple[Unsafe, ...] = ()
    searched: bool = True  # False: the rest of the plan advised before (nothing searched)

    def plan_text(self, option: tuple[int, bool] | None = None) -> str:
        """The advice in sentences (``option``: the menu option doing the first interaction, and
        whether exactly, or only as the first step of the way to it)."""
        menu = ""
        if option is not None and option[1]:
            menu = f" Menu option {option[0]} does that first interaction."
        elif option is not None:
            menu = (
                f" Menu option {option[0]} is the first step of the way to it (no option does "
                "it from here exactly)."
            )
        steps = (
            f" It takes {self.interactions} interactions; the first: {self.first_words}."
            if self.interactions > 1
            else ""
        )
        if self.kind == "test":
            return (
                f"Next safe test (the explorer's choice from here): {self.test_words}. "
                f"{self.why}{steps}{menu}"
            )
        if self.kind == "last_resort":
            return (
                "No safe test is left: every test left was found to risk the goal (see below). "
                f"The explorer's last resort: {self.test_words}. {self.why}{steps}{menu}"
            )
        if self.kind == "goal":
            return (
                "No test is left that the explorer needs: the verified rules give a plan to the "
                f"goal in {_count(self.interactions)}; the first: {self.first_words}.{menu}"
            )
        return "No test is left and the verified rules give no plan to the goal from here."

    def unsafe_text(self) -> str:
        """The tests ruled out here, one a line."""
        if not self.unsafe:
            return "Tests found unsafe here: none."
        lines = ["Tests found unsafe here (they could leave the level unsolvable):"]
        lines += [f"- {u.words} (tests {u.test}): {u.reason}" for u in self.unsafe]
        return "\n".join(lines)


@dataclass
class _Plan:
    """The last advised plan: the rules it was made with, the states it passes, its advice."""

    rules: frozenset[Any]
    found: Found
    states: list[Belief]  # the state before each move
    advice: Advice


@dataclass
class Advisor:
    """The explorer's next safe test for one episode (see the module docstring).

    Args:
        width, height: the grid's size.
        max_expansions: search budget of a test plan (the goal plan gets four times as much).
        safety_budget: search budget per outcome of the safety check.
        max_bans: unsafe instances to rule out per turn before giving up on a safe test.
        max_listed: unsafe tests listed per turn.
    """

    width: int
    height: int
    max_expansions: int = 500
    safety_budget: int = 30
    max_bans: int = 12
    max_listed: int = 4
    order: TestOrder = field(init=False)
    geo: Geometry = field(init=False)
    #: Instances found unsafe this episode, with the reason.
    banned: dict[Instance, Unsafe] = field(init=False, default_factory=dict)
    _verdicts: dict[tuple[Instance, frozenset[Any]], list[Any]] = field(
        init=False, default_factory=dict
    )
    _last: _Plan | None = field(init=False, default=None)
    _model: Model | None = field(init=False, default=None)
    #: The test the last advice made next (situation, state before, move, rules), and the cells
    #: a walk was blocked at since: a test tried that showed nothing is asked again elsewhere.
    _test_now: tuple[Situation, Belief, Move, frozenset[Any]] | None = field(
        init=False, default=None
    )
    _bumped: set[tuple[int, int]] = field(init=False, default_factory=set)

    def __post_init__(self) -> None:
        self.order = TestOrder(self.max_expansions)
        self.geo = Geometry.of(self.width, self.height)

    def saw(self, events: Iterable[Event]) -> None:
        """An executed step's events (a walk blocked at the advised test's cell: it was tried)."""
        self._bumped |= {e.at for e in events if isinstance(e, Blocked)}

    def advise(self, snap: Snapshot, rules: Iterable[Any]) -> Advice:
        """The advice for the perceived state ``snap`` over the verified ``rules``."""
        belief = Belief.of(snap)
        model = Model(self.geo, Knowledge.of(rules))
        self._model = model
        self._judge_tried(model, belief)
        advice = self._carry(model, belief) or self._search(model, belief)
        self._test_now = None
        if advice.first is not None and advice.interactions == 1 and advice.kind != "goal":
            last = self._last
            if last is not None and last.found.key is not None:
                before = last.states[-1]
                self._test_now = (last.found.key, before, advice.first, model.k.rules)
        return advice

    def _judge_tried(self, model: Model, belief: Belief) -> None:
        """As the explorer does after a test (:meth:`~.probes.TestOrder.showed_nothing`): the
        test advised last turn was walked into, nothing changed and nothing was learned (a
        crate on the grid's edge), so that instance is dropped and the test asked elsewhere."""
        tried, bumped = self._test_now, self._bumped
        self._test_now, self._bumped = None, set()
        if tried is None or tried[3] != model.k.rules or self.geo.xy(tried[2].cell) not in bumped:
            return
        key, before, move, _ = tried
        if self.order.showed_nothing(model, key, before, move, belief):
            self._last = None

    def _search(self, model: Model, belief: Belief) -> Advice:
        """The advice from a new search (:meth:`_choose`)."""
        found, last_resort = self._choose(model, belief)
        guarded = _guarded(model, belief)
        if found is None:
            self._last = None
            return Advice("none", unsafe=self._unsafe_here(belief, guarded))
        advice = self._advice(model, belief, found, last_resort, guarded)
        states = plan_states(belief, found)
        self._last = None if states is None else _Plan(model.k.rules, found, states, advice)
        return advice

    # ------------------------------------------------------------------ choosing
    def _choose(self, model: Model, belief: Belief) -> tuple[Found | None, bool]:
        """The order's next safe test, else the goal; else the first unsafe test (last resort)."""
        first_unsafe: list[Found] = []

        def propose(m: Model, b: Belief) -> Found | None:
            order = self.order
            saved, tried = set(order.banned), set(order.tried)
            order.banned |= set(self.banned)
            try:
                for _ in range(self.max_bans):
                    found = order.next_test(m, b)
                    if found is None or found.key is None:
                        return found
                    pre = _pre(found, b)
                    instance = (found.key, pre.key(), found.moves[-1])
                    fatal = self._fatal(m, pre, found, b, instance)
                    if not fatal:
                        return found
                    self.banned[instance] = Unsafe(
                        found.key.text,
                        move_words(m, pre, found.moves[-1], found.key),
                        _fatal_reason(fatal),
                    )
                    order.banned.add(instance)
                    if not first_unsafe:
                        first_unsafe.append(found)
            finally:
                # as the seeker's fallback: classes found out of reach with instances banned
                # say nothing about the next turn
                order.banned, order.tried = saved, tried
            return None

        found = next_plan(self.order, model, belief, propose)
        if found is None and first_unsafe:
            return first_unsafe[0], True
        if found is None and self.banned:  # every test left was found unsafe on an earlier turn
            again = self.order.next_test(model, belief)
            return again, again is not None
        return found, False

    def _fatal(
        self, model: Model, pre: Belief, found: Found, start: Belief, instance: Instance
    ) -> list[Any]:
        key = (instance, model.k.rules)
        if key not in self._verdicts:
            assert found.key is not None
            self._verdicts[key] = fatal_test(
                model, pre, found.moves[-1], found.key, self.safety_budget, start
            )
        return self._verdicts[key]

    def _carry(self, model: Model, belief: Belief) -> Advice | None:
        """The rest of the last plan (:func:`resume_at`), the memory unchanged since."""
        last = self._last
        if last is None or last.rules != model.k.rules:
            return None
        i = resume_at(last.states, last.found, model, belief)
        if i is None:
            return None
        a = last.advice
        if i == 0:
            return replace(a, searched=False)
        found = last.found
        rest = found.moves[i:]
        key = found.key if len(rest) == 1 else None
        first = move_words(model, last.states[i], rest[0], key)
        return replace(a, first=rest[0], first_words=first, interactions=len(rest), searched=False)

    def option(self, menu: Menu, snap: Snapshot, advice: Advice) -> tuple[int, bool] | None:
        """The menu option for the advice's first interaction (:func:`menu_option`)."""
        if advice.first is None or self._model is None:
            return None
        return menu_option(menu, snap, self._model, advice.first)

    # ------------------------------------------------------------------ wording
    def _advice(
        self,
        model: Model,
        belief: Belief,
        found: Found,
        last_resort: bool,
        guarded: list[Unsafe],
    ) -> Advice:
        first = found.moves[0]
        alone = len(found.moves) == 1
        first_words = move_words(model, belief, first, found.key if alone else None)
        unsafe = self._unsafe_here(belief, guarded)
        if found.goal or found.key is None:
            return Advice("goal", None, "", "", first, first_words, len(found.moves), unsafe)
        pre = _pre(found, belief)
        s = found.key
        why = situation_why(model, pre, s)
        if not last_resort:
            why += " No outcome the rules allow leaves the goal unreachable (checked by search)."
        kind = "last_resort" if last_resort else "test"
        words = move_words(model, pre, found.moves[-1], s)
        return Advice(kind, s.text, words, why, first, first_words, len(found.moves), unsafe)

    def _unsafe_here(self, belief: Belief, guarded: list[Unsafe]) -> tuple[Unsafe, ...]:
        """The tests found unsafe in the current state (the same cells and load: one walk away;
        most recent first), then the crate guard's, bounded."""
        here = (belief.cells, belief.under, belief.carrying)
        banned = [
            u
            for (_, (cells, under, _, carrying), _), u in self.banned.items()
            if (cells, under, carrying) == here
        ]
        seen: dict[tuple[str, str], Unsafe] = {}
        for u in [*reversed(banned), *guarded]:
            seen.setdefault((u.test, u.words), u)
        return tuple(seen.values())[: self.max_listed]


def fatal_test(
    model: Model, b: Belief, m: Move, s: Situation, budget: int, start: Belief | None = None
) -> list[list[Rule]]:
    """:func:`~.hypotheses.fatal_outcomes`, plus the outcomes it cannot see of a walk into a
    colour nothing is known about: under ``pushable`` the walk pushes the cell, and where
    another colour lies beyond it, what that push does is unknown too (``fatal_outcomes``
    predicts no state for it and counts the outcome harmless), so the push's own outcomes are
    checked in the world where the colour is pushable (walking down into a crate above the only
    gap to the goal pushes it into the gap)."""
    fatal = fatal_outcomes(model, b, m, s, budget, start)
    if fatal or not isinstance(s, Walk) or model.k.walk(s.target, s.carrying) is not None:
        return fatal
    beyond = model.geo.step[m.d][m.cell]
    target = colour_of(b.cells[beyond]) if beyond >= 0 else None
    if target is None or target == GOAL_COLOUR:
        return fatal
    pushable = parse_rule(f"pushable({s.target})")
    pushy = Model(model.geo, Knowledge.of([*model.k.rules, pushable]))
    if pushy.k.push(s.target, target, s.carrying) is not None:
        return fatal
    inner = fatal_outcomes(pushy, b, m, Push(s.target, target, s.carrying), budget, start)
    return [[pushable, *outcome] for outcome in inner]


def _pre(found: Found, start: Belief) -> Belief:
    """The state the plan's last move starts from."""
    pre = found.predicted[-2] if len(found.predicted) > 1 else start
    return pre or start


def _guarded(model: Model, belief: Belief) -> list[Unsafe]:
    """Tests one interaction away that the crate guard rejects (too few crates would be left
    able to reach the buttons)."""
    guard = CrateGuard.of(model, belief)
    if guard is None:
        return []
    out = []
    for _, o in model.outcomes(belief, model.region(belief)):
        if o.key is None or o.after is not None or o.goal:
            continue
        if not guard.test_ok(o.key, belief, o.move):
            reason = (
                "if it moves the crate on, fewer crates could still be pushed onto the buttons "
                "than there are buttons (the explorer's crate guard)"
            )
            out.append(Unsafe(o.key.text, move_words(model, belief, o.move, o.key), reason))
    return out


def _fatal_reason(fatal: list[Any]) -> str:
    """The outcomes that lose the level: each the rules it would make hold ("and"), "or"
    between outcomes."""
    if not any(fatal):
        return "the way there already leaves no plan to the goal"
    named = [" and ".join(r.text for r in outcome) for outcome in fatal if outcome]
    shown = " or ".join(named[:2]) + (" or ..." if len(named) > 2 else "")
    return f"if {shown} held, no plan to the goal would be left"


def situation_words(s: Situation) -> str:
    """What the test tries, in words ("pushing orange into brown")."""
    held = f" while carrying {s.carrying}" if isinstance(s, Walk | Push) and s.carrying else ""
    if isinstance(s, Walk):
        return f"walking into {s.target}{held}"
    if isinstance(s, Push):
        into = f"into {s.target}" if s.target is not None else "over the floor"
        return f"pushing {s.mover} {into}{held}"
    if isinstance(s, Press):
        return f"pushing {s.mover} onto {s.button} (do doors open?)"
    return f"pushing {s.mover} off {s.button} (do open doors close?)"


def situation_why(model: Model, b: Belief, s: Situation) -> str:
    """Which unknown interaction a test settles: the outcomes the vocabulary allows for it."""
    doors = door_colours(model, b)
    outcomes = hypotheses(model.k, s, doors)
    names = [", ".join(r.text for r in o) or "nothing changes" for o in outcomes]
    shown = "; ".join(names[:SHOWN_OUTCOMES]) + ("; ..." if len(names) > SHOWN_OUTCOMES else "")
    bits = information(model.k, s, doors)
    return (
        f"No verified rule says what {situation_words(s)} does: the rule vocabulary allows "
        f"{len(outcomes)} outcomes ({shown}); the test rules out all but one ({bits:.1f} bits)."
    )


def move_words(model: Model, b: Belief, m: Move, key: Situation | None = None) -> str:
    """One interaction from state ``b`` in words, with positions (``key``: the situation it
    tests, if any)."""
    geo = model.geo
    x, y = geo.xy(m.cell)
    c = colour_of(b.cells[m.cell])
    d = DIRECTION_NAMES[m.d]
    held = f" carrying the {b.carrying} object" if b.carrying else ""
    if c == GOAL_COLOUR:
        return f"walk onto the green cell (the goal) at ({x},{y})"
    pushes = isinstance(key, Push | Press | Release) or (
        key is None and c is not None and c in model.k.pushable
    )
    if not pushes:
        what = model.k.walk(c, b.carrying) if c is not None else None
        verb = {"picked_up": "pick up", "opened": "open"}.get(what or "", "walk into")
        return f"{verb} the {c} cell at ({x},{y}), moving {d}{held}"
    beyond = geo.step[m.d][m.cell]
    if beyond < 0:
        return f"push the {c} cell at ({x},{y}) {d} against the grid's edge{held}"
    bx, by = geo.xy(beyond)
    t = colour_of(b.cells[beyond])
    onto = f"into the {t} cell at ({bx},{by})" if t else f"onto the floor at ({bx},{by})"
    off = colour_of(b.under[m.cell])
    left = f", off the {off} cell it covers" if off else ""
    return f"push the {c} cell at ({x},{y}) {d} {onto}{left}{held}"


def _count(n: int) -> str:
    return f"{n} interaction" if n == 1 else f"{n} interactions"


def advised_option(prompt: str) -> int | None:
    """The menu option a turn's ``[Safe experiment]`` section names, if any: what a planner that
    only follows the advice picks (``benchmarks/discovery_advice.py``, the tests)."""
    found = _OPTION.search(prompt)
    return int(found.group(1)) if found else None
