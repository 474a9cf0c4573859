"""Where a level's curated gold rules fall short of predicting its steps, and why.

The curated gold set of a level (:func:`escagent.memory.gold.gold_rules`) says what the level is
about, translated from the thesis' gold NLWM sentences; the complete true world model
(:func:`escagent.memory.predict.true_rules`) says everything that holds about its colours and
predicts every step. Every interaction the gold set leaves ``unknown`` is one no gold sentence
speaks about; measured on every built-in level and every shipped test level, they are of these
kinds only (:data:`OMISSIONS`), and the gold set never predicts a step wrongly:

* ``blocked push``: a crate pushed into something that stops it (a wall, a door, a key, another
  crate) stays, ``push(X into T[, carrying K]) -> blocked``: the thesis says crates are pushable,
  not where they stop;
* ``carrying into a wall``: walking into a wall or a closed door while carrying the key,
  ``blocks(carrying yellow, C)``: ``blocks(C)`` (the thesis' "grey is a wall") speaks of an agent
  that carries nothing, as every rule without ``carrying`` does;
* ``slide onto brown or green``: a crate pushed onto a brown cell or the goal slides onto it,
  ``push(X onto brown)``, ``push(X onto green)``: the gold names the first only where no crate
  reaches a button otherwise, and the thesis never says where a crate may go but a button;
* ``effect of an untagged mechanic``: a push with an effect (a crate absorbing a key, ...) on a
  level not designed around it.

:func:`gold_shortfall` counts them on recorded steps, so the shortfall is a number, not a guess.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

from .gold import gold_rules
from .predict import Predictor, Step, true_rules
from .rules import Rule, RuleKind

BLOCKED_PUSH = "blocked push"
CARRYING_INTO_WALL = "carrying into a wall"
SLIDE_ONTO = "slide onto brown or green"
UNTAGGED_EFFECT = "effect of an untagged mechanic"
#: The kinds of interaction no curated gold sentence covers (see the module docstring).
OMISSIONS: tuple[str, ...] = (BLOCKED_PUSH, CARRYING_INTO_WALL, SLIDE_ONTO, UNTAGGED_EFFECT)
#: A step the gold set predicts wrongly, or leaves unknown for a reason not above (never seen).
UNEXPLAINED = "unexplained"


def omission(rule: Rule) -> str:
    """The kind of :data:`OMISSIONS` a rule of the complete world model belongs to when the gold
    set lacks it (:data:`UNEXPLAINED` for any other rule)."""
    effects = rule.becomes or rule.target_becomes or rule.target_disappears or rule.loses_key
    if rule.kind is RuleKind.PUSH:
        return UNTAGGED_EFFECT if effects else BLOCKED_PUSH
    if rule.kind is RuleKind.BLOCKS and rule.carrying is not None:
        return CARRYING_INTO_WALL
    if rule.kind is RuleKind.SLIDES:
        return SLIDE_ONTO
    return UNEXPLAINED


def gold_shortfall(
    level: object, steps: Sequence[Step], gold: Iterable[Rule] | None = None
) -> Counter[str]:
    """Interaction steps of ``steps`` (recorded on ``level``) the gold set does not predict, by
    kind: ``"predicted"`` counts the ones it does; the other keys are :data:`OMISSIONS` (the
    complete world model's deciding rules the gold lacks) or :data:`UNEXPLAINED`."""
    gold_set = list(gold) if gold is not None else gold_rules(level)  # type: ignore[arg-type]
    have = set(gold_set)
    ours, full = Predictor(gold_set), Predictor(true_rules(level))  # type: ignore[arg-type]
    out: Counter[str] = Counter()
    for step in steps:
        if step.outcome.plain:
            continue
        got = ours.predict(step.before, step.action).outcome
        if got == step.outcome:
            out["predicted"] += 1
            continue
        if got.kind != "unknown":
            out[UNEXPLAINED] += 1  # a wrong prediction
            continue
        lacking = full.predict(step.before, step.action).rules - have
        kinds = {omission(r) for r in lacking} or {UNEXPLAINED}
        out[UNEXPLAINED if UNEXPLAINED in kinds or len(kinds) > 1 else kinds.pop()] += 1
    return out


__all__ = [
    "BLOCKED_PUSH",
    "CARRYING_INTO_WALL",
    "OMISSIONS",
    "SLIDE_ONTO",
    "UNEXPLAINED",
    "UNTAGGED_EFFECT",
    "gold_shortfall",
    "omission",
]
