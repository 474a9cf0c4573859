"""Rule hypotheses for the situations no verified rule predicts, and a believed world that plans
through them.

For a test situation (:data:`~escagent.planning.believed.Situation`) :func:`hypotheses` lists the
outcomes the rule vocabulary (:mod:`escagent.memory.rules`) allows, each as the rules that would
hold; one test rules out all but one of them, so a test is worth ``log2(len(hypotheses))`` bits
(:func:`information`). :func:`assumed_rules` picks the *favourable* hypothesis of each open
situation (an unknown colour can be walked through, a push into an unknown colour removes it, a
carried object opens what it is carried into, covering every button opens every door, nothing
comes back;
the one prior: grey, the frame, stops pushes and carried objects):
the world in which the goal is easiest to reach. :class:`Hypothetical` is the believed world
(:class:`~escagent.planning.believed.Model`) that predicts an open situation by that hypothesis,
marking the move as assumed (``Outcome.assumed``) and charging ``test_cost`` for it, so that a
goal search over it finds a plan that relies on as few untested situations as it can.

The safety criterion (:func:`fatal_outcomes`): a test is *unsafe* when some allowed outcome leaves
a state from which the goal is unreachable even in the favourable world (then it is unreachable
under every remaining hypothesis, as far as the favourable world dominates them). The check costs
one bounded goal search per outcome (a few per test); a search that runs out of budget counts as
"maybe solvable" (it only flags outcomes it can prove fatal).
"""

from __future__ import annotations

import math

from escagent.memory.knowledge import Knowledge
from escagent.memory.rules import Rule, parse_rule
from escagent.vocab import CRATE_COLOURS, GOAL_COLOUR, WALL_COLOUR

from .believed import (
    VANISHED,
    Belief,
    Geometry,
    Model,
    Move,
    Outcome,
    Press,
    Push,
    SearchStats,
    Situation,
    Walk,
    colour,
    search,
)
from .probes import _dead_crates, possible_situations


def hypotheses(k: Knowledge, s: Situation, doors: set[str]) -> list[list[Rule]]:
    """The outcomes the vocabulary allows for ``s``, each as the rules that would hold (an empty
    list: the interaction changes nothing no rule states, e.g. a push that moves nothing).
    ``doors``: the colours a button could open (present, not passable, not pushable)."""
    if isinstance(s, Walk):
        return _walk_hypotheses(k, s)
    if isinstance(s, Push):
        return _push_hypotheses(s)
    if isinstance(s, Press):
        return [
            [],
            *([_rule(f"push({s.mover} onto {s.button}) -> {d} disappears")] for d in doors),
            *([_rule(f"push({s.mover} onto last {s.button}) -> {d} disappears")] for d in doors),
        ]
    return [[], *([_rule(f"push({s.mover} off {s.button}) -> {d} reappears")] for d in doors)]


def _walk_hypotheses(k: Knowledge, s: Walk) -> list[list[Rule]]:
    c = s.target
    if c == GOAL_COLOUR:
        return [[_rule(f"goal({c})")]]
    out: list[list[Rule]] = []
    if k.walk(c, None) is None:
        out += [[_rule(f"{kind}({c})")] for kind in ("passable", "blocks", "pickup", "pushable")]
    if s.carrying is not None:
        out += [
            [_rule(f"blocks(carrying {s.carrying}, {c})")],
            [_rule(f"opens(carrying {s.carrying}, {c})")],
        ]
    return out


def _push_hypotheses(s: Push) -> list[list[Rule]]:
    x, t = s.mover, s.target
    if t is None:
        return [[_rule(f"pushable({x})")], []]
    carrying = f", carrying {s.carrying}" if s.carrying else ""
    head = f"push({x} into {t}{carrying}) -> "
    other = f"other {t}" if t == x else t
    effects = ["blocked", f"{other} disappears"]
    effects += [f"{x} becomes {y}, {other} disappears" for y in sorted(CRATE_COLOURS - {x})]
    effects += [f"{other} becomes {y}" for y in sorted(CRATE_COLOURS - {t})]
    if s.carrying:
        effects += [
            f"{x} becomes {y}, agent loses {s.carrying}" for y in sorted(CRATE_COLOURS - {x})
        ]
    out = [[_rule(head + e)] for e in effects]
    if not s.carrying:
        out.append([_rule(f"push({x} onto {t})")])
    return out


def information(k: Knowledge, s: Situation, doors: set[str]) -> float:
    """Bits a test of ``s`` yields: it rules out every hypothesis but one (uniform prior)."""
    return math.log2(max(2, len(hypotheses(k, s, doors))))


def door_colours(model: Model, b: Belief) -> set[str]:
    """Colours a button could open: present, not known passable, not pushable, not the goal and
    not the frame colour (grey: the explorer's one prior about walls)."""
    present = {c for c in map(colour, set(b.cells)) if c is not None}
    k = model.k
    return {
        c
        for c in present
        if c not in (GOAL_COLOUR, WALL_COLOUR) and not k.passable(c) and c not in k.pushable
    }


def assumed_rules(
    model: Model, b: Belief, open_situations: set[Situation], doors: set[str]
) -> list[Rule]:
    """The favourable hypothesis of every open situation (see the module docstring)."""
    k = model.k
    out: list[Rule] = []
    for s in open_situations:
        frame = _frame_rule(s)
        if frame is not None:
            out.append(frame)
        elif isinstance(s, Walk):
            if s.target == GOAL_COLOUR:
                continue
            if k.walk(s.target, None) is None:
                out.append(_rule(f"passable({s.target})"))
            elif s.carrying is not None:
                out.append(_rule(f"opens(carrying {s.carrying}, {s.target})"))
        elif isinstance(s, Push) and s.target is not None:
            carrying = f", carrying {s.carrying}" if s.carrying else ""
            other = f"other {s.target}" if s.target == s.mover else s.target
            if k.passable(s.target) and not s.carrying:
                out.append(_rule(f"push({s.mover} onto {s.target})"))
            else:
                out.append(
                    _rule(f"push({s.mover} into {s.target}{carrying}) -> {other} disappears")
                )
        elif isinstance(s, Press):
            # "once every button is covered": never contradicted by a first button that
            # opened nothing, and the same as "onto" where there is one button
            out += [_rule(f"push({s.mover} onto last {s.button}) -> {d} disappears") for d in doors]
    return out


def _frame_rule(s: Situation) -> Rule | None:
    """The explorer's one prior about the frame colour (grey): nothing passes it (walking into
    it, pushing into it, carrying things into it are assumed blocked, so no plan tests them)."""
    if isinstance(s, Push) and s.target == WALL_COLOUR:
        carrying = f", carrying {s.carrying}" if s.carrying else ""
        return _rule(f"push({s.mover} into {WALL_COLOUR}{carrying}) -> blocked")
    if isinstance(s, Walk) and s.target == WALL_COLOUR:
        if s.carrying is None:
            return _rule(f"blocks({WALL_COLOUR})")
        return _rule(f"blocks(carrying {s.carrying}, {WALL_COLOUR})")
    return None


class Hypothetical(Model):
    """The believed world of ``verified`` rules that predicts what they leave open by the
    ``assumed`` rules: such moves are marked ``assumed`` and cost ``test_cost`` more.
    ``banned``: (situation, belief key, move) instances that stay tests (found unsafe);
    ``not_assumed``: situations no plan may assume this round."""

    def __init__(
        self,
        geo: Geometry,
        verified: Knowledge,
        assumed: list[Rule],
        test_cost: int = 4,
        banned: set[tuple[Situation, tuple[bytes, bytes, int, str | None], Move]] | None = None,
        not_assumed: set[Situation] | None = None,
    ) -> None:
        super().__init__(geo, verified)
        self.assumed = Model(geo, Knowledge.of([*verified.rules, *assumed]))
        self.test_cost = test_cost
        self.banned = banned if banned is not None else set()
        self.not_assumed = not_assumed if not_assumed is not None else set()
        #: Colours an assumed walk may also pick up (see :meth:`outcomes`).
        self.pickups: set[str] = set()
        #: Cost walks by shortest paths over the region instead of by Manhattan distance (see
        #: :meth:`outcomes`).
        self.exact_walks = False

    def region(self, b: Belief) -> int:
        """The verified region, grown from the agent's cell even when it stands on a colour it
        only assumes passable."""
        agent = 1 << (8 * b.agent)
        return self.grow(agent, self.mask(b.cells, self.walk_table) | agent)

    def outcomes(self, b: Belief, reg: int) -> list[tuple[int, Outcome]]:
        """The interactions of :meth:`Model.outcomes`, and for each assumed walk into one of
        the ``pickups`` colours empty-handed, also the other favourable outcome: picked up."""
        out = super().outcomes(b, reg)
        if self.exact_walks:
            dist = self._distances(b.agent, reg)
            far = len(b.cells)
            out = [(dist.get(o.move.approach, far), o) for _, o in out]
        if not self.pickups or b.carrying is not None:
            return out
        extra: list[tuple[int, Outcome]] = []
        for walk, o in out:
            key = o.key
            if o.assumed and isinstance(key, Walk) and key.target in self.pickups:
                cells = bytearray(b.cells)
                cells[o.move.cell] = 0
                after = Belief(bytes(cells), b.under, o.move.cell, key.target)
                extra.append((walk, Outcome(o.move, after, key, assumed=True)))
        return out + extra

    def _distances(self, agent: int, reg: int) -> dict[int, int]:
        """Steps from ``agent`` to every cell of the region ``reg`` (a mask), by shortest paths:
        one flood layer per step (a plan whose walks the Manhattan distance underestimates,
        around a ring, is costed at what it walks)."""
        n = len(self.geo.step[0])
        dist: dict[int, int] = {}
        seen = layer = 1 << (8 * agent)
        d = 0
        while layer:
            raw = layer.to_bytes(n, "little")
            f = raw.find(1)
            while f >= 0:
                dist[f] = d
                f = raw.find(1, f + 1)
            grown = layer
            for k in range(4):
                grown |= self._shift(layer, k)
            layer = grown & reg & ~seen
            seen |= layer
            d += 1
        return dist

    def interact(self, b: Belief, m: Move) -> Outcome | None:
        o = super().interact(b, m)
        if o is None or o.after is not None or o.goal or o.key is None:
            return o
        if o.key in self.not_assumed or (self.banned and (o.key, b.key(), m) in self.banned):
            return o
        a = self.assumed.interact(b, m)
        if a is None:
            code = b.cells[m.cell]
            if not self.assumed.walkable[code]:
                return o
            after = Belief(b.cells, b.under, m.cell, b.carrying)  # walked onto it
        elif a.after is None:
            return o
        else:
            after = a.after
        return Outcome(m, after, o.key, goal=a.goal if a is not None else False, assumed=True)


def outcome_after(model: Model, b: Belief, m: Move, rules: list[Rule]) -> Belief:
    """The believed state after the test ``m`` from ``b`` if ``rules`` held (unchanged when
    they predict nothing: a blocked push)."""
    world = Model(model.geo, Knowledge.of([*model.k.rules, *rules]))
    o = world.interact(b, m)
    if o is None or o.after is None:
        if o is None and world.walkable[b.cells[m.cell]]:
            return Belief(b.cells, b.under, m.cell, b.carrying)
        return b
    return o.after


def fatal_outcomes(
    model: Model,
    b: Belief,
    m: Move,
    s: Situation,
    budget: int,
    start: Belief | None = None,
    strict: bool = True,
) -> list[list[Rule]]:
    """The allowed outcomes of testing ``s`` by ``m`` from ``b`` after which no plan to the goal
    exists even in the favourable world, or, where the level was solvable before the test with
    the colours not yet walked into blocking, no longer is with them blocking (each proved by
    an exhausted search). With ``start`` (the
    state the plan to the test begins in): ``[[]]`` when the moves from ``start`` to ``b``
    already made the level unsolvable (a crate pushed where it is lost, on the way)."""
    doors = door_colours(model, b)
    fatal: list[list[Rule]] = []
    seen: set[tuple[bytes, bytes, int, str | None]] = set()
    unknown = unknown_colours(model.k, b)  # before the test: they may be walked or pushed
    if not _solvable(model.geo, model.k, b, None, doors, budget, unknown):
        if start is not None and _solvable(model.geo, model.k, start, None, doors, budget, unknown):
            return [[]]  # the walk to the test already spoils the level
        return []  # already lost whatever happens: no outcome makes it worse
    for rules in hypotheses(model.k, s, doors):
        after = outcome_after(model, b, m, rules)
        if after.key() in seen or after.key() == b.key():
            continue  # nothing moved: the outcome teaches, it does not damage
        seen.add(after.key())
        k = Knowledge.of([*model.k.rules, *rules])
        made = {c for r in rules for c in (r.becomes, r.target_becomes) if c}
        made &= unknown_colours(k, after)
        if not _solvable(model.geo, k, after, s, doors, budget, made):
            fatal.append(rules)  # lost even if everything else goes well
        elif (
            strict
            and not _solvable(model.geo, k, after, s, doors, budget, made, True)
            and _solvable(model.geo, k, b, s, doors, budget, made, True)
        ):
            fatal.append(rules)  # lost if the colours not yet walked into block
    return fatal


def _solvable(
    geo: Geometry,
    k: Knowledge,
    b: Belief,
    tested: Situation | None,
    doors: set[str],
    budget: int,
    made: set[str],
    strict: bool = False,
) -> bool:
    """Whether a goal plan may exist in a favourable world of ``k`` from ``b`` (False only
    when exhausted searches proved that none does). Unknown colours an outcome ``made`` (a crate
    that changed colour) are tried both ways, walked through and pushed: neither world dominates
    the other. ``strict``: the colours nothing is known about block the agent instead (the
    other extreme of the walk hypotheses; pushes and buttons stay favourable)."""
    if strict:
        walked = tested.target if isinstance(tested, Walk) else None
        blocking = unknown_colours(k, b) - made - {walked}
        k = Knowledge.of([*k.rules, *(_rule(f"blocks({c})") for c in sorted(blocking))])
    for pushy in (set(), made) if made else (set(),):
        stats = SearchStats()
        world = favourable_world(geo, k, b, doors, tested, pushy)
        # dead crates: the crates of that world, against the obstacles verified now (a door that
        # only buttons open stays closed for the count: the crates must get there first)
        crates = Knowledge.of([*k.rules, *(_rule(f"pushable({c})") for c in sorted(pushy))])
        prune = _dead_crates(Model(geo, crates), b)
        found = search(
            world, b, _no_test, goal=True, prune=prune, max_expansions=budget, stats=stats
        )
        if found is not None:
            return True
        if not stats.exhausted:
            return True
    return False


def favourable_world(
    geo: Geometry,
    k: Knowledge,
    b: Belief,
    doors: set[str],
    tested: Situation | None = None,
    pushy: set[str] | None = None,
    test_cost: int = 4,
    banned: set[tuple[Situation, tuple[bytes, bytes, int, str | None], Move]] | None = None,
    pickups: bool = False,
) -> Hypothetical:
    """The believed world of ``k`` whose open situations (but ``tested``) take their favourable
    hypothesis; ``pushy``: unknown colours assumed pushable rather than passable.
    ``pickups``: an unknown colour walked into empty-handed may also be picked up (a plan may
    take either outcome), and what is picked up opens every colour not known to let it pass."""
    extra = [_rule(f"pushable({c})") for c in sorted(pushy or ())]
    assumed_k = Knowledge.of([*k.rules, *extra]) if extra else k
    view = Model(geo, assumed_k)
    still_open = possible_situations(view, b) - {tested}
    rules = [*extra, *assumed_rules(view, b, still_open, doors)]
    held: set[str] = set()
    if pickups and b.carrying is None:
        held = unknown_colours(k, b) - (pushy or set()) - {WALL_COLOUR}
        present = {c for c in map(colour, set(b.cells)) if c is not None}
        for u in sorted(held):
            for c in sorted(present - {u, GOAL_COLOUR, WALL_COLOUR}):
                if k.walk(c, u) is None and not k.passable(c) and c not in assumed_k.pushable:
                    rules.append(_rule(f"opens(carrying {u}, {c})"))
    world = Hypothetical(geo, k, rules, test_cost, banned)
    world.pickups = held
    return world


def unknown_colours(k: Knowledge, b: Belief) -> set[str]:
    """Colours present in ``b`` that no verified rule says anything about walking into."""
    present = {c for c in map(colour, set(b.cells)) if c is not None}
    return {c for c in present if c != GOAL_COLOUR and k.walk(c, None) is None}


def _no_test(s: Situation, b: Belief, m: Move) -> tuple[int, int] | None:
    return None


def _rule(text: str) -> Rule:
    return parse_rule(text)


__all__ = [
    "VANISHED",
    "Hypothetical",
    "assumed_rules",
    "door_colours",
    "fatal_outcomes",
    "hypotheses",
    "information",
    "outcome_after",
]
