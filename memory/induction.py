"""Evidence from contacts: which rules a step confirms or contradicts, and which rules it suggests.

:func:`evidence` judges one rule against one :class:`~escagent.memory.percept.Contact`: ``+1`` (the
contact is the rule's situation and came out as the rule says), ``-1`` (its situation, another
outcome) or ``0`` (not its situation). :func:`induce` names the rules a contact is evidence *for*,
so hypotheses spring up from events alone: moving into brown suggests ``passable(brown)``, being
stopped by grey ``blocks(grey)``, a crate pushed onto the last pink with doors vanishing the button
rule, and so on. Evidence against is only ever recorded for rules the memory already holds.

Only contacts produce evidence. What a planner claims about a rule (see
:meth:`escagent.memory.Memory.propose`) never reaches these functions.
"""

from __future__ import annotations

from collections.abc import Callable

from escagent.types import Pos

from .percept import NOT_A_CRATE, Contact
from .rules import Rule, RuleKind

Verdict = int  # +1 for, -1 against, 0 not its situation


def _walk_rule(outcome: str, *, state_free: bool) -> Callable[[Rule, Contact], Verdict]:
    def judge(rule: Rule, c: Contact) -> Verdict:
        if c.kind != "walk" or c.colour != rule.colour:
            return 0
        if not state_free and c.carrying != rule.carrying:
            return 0
        if c.outcome == outcome:
            return 1
        if c.outcome == "stuck" or (rule.kind is RuleKind.PASSABLE and c.outcome == "goal"):
            return 0  # a stuck crate says nothing about its own colour; the goal is entered too
        return -1

    return judge


def _not_a_crate(rule: Rule, c: Contact) -> Verdict:
    """A walk into the rule's pushed colour that pushed nothing refutes any push rule about it."""
    return -1 if c.kind == "walk" and c.colour == rule.colour and c.outcome in NOT_A_CRATE else 0


def _pushable(rule: Rule, c: Contact) -> Verdict:
    if c.kind == "walk":
        return _not_a_crate(rule, c)
    if c.colour != rule.colour or c.target is not None:
        return 0
    return 1 if c.moved else -1


def _slides(rule: Rule, c: Contact) -> Verdict:
    if c.kind == "walk":
        return _not_a_crate(rule, c)
    if c.colour != rule.colour or c.target != rule.target:
        return 0
    return 1 if c.moved else -1


def _push(rule: Rule, c: Contact) -> Verdict:
    if c.kind == "walk":
        return _not_a_crate(rule, c)
    if c.colour != rule.colour or c.target != rule.target or c.carrying != rule.carrying:
        return 0
    same = (
        not c.moved
        and c.becomes == rule.becomes
        and c.target_becomes == rule.target_becomes
        and c.target_disappears == rule.target_disappears
        and c.loses_key == rule.loses_key
    )
    return 1 if same else -1


def _door_push(rule: Rule, c: Contact) -> Verdict | None:
    """The common part of the door rules: None when the contact is a push of the rule's colour
    that the door check must judge, else the verdict."""
    if c.kind == "walk":
        return _not_a_crate(rule, c)
    if c.colour != rule.colour:
        return 0
    return None


def _press(rule: Rule, c: Contact, *, last: bool = False) -> Verdict:
    early = _door_push(rule, c)
    if early is not None:
        return early
    if c.target != rule.target:
        return 0
    if not c.moved:
        return -1  # the rule says the pushed cell goes onto the target
    doors = c.visible_before.get(rule.doors or "", frozenset())
    if not doors or (last and not c.covers_all):
        return 0  # nothing could disappear, or another target cell is still uncovered
    return 1 if doors <= c.vanished else -1


def _press_all(rule: Rule, c: Contact) -> Verdict:
    return _press(rule, c, last=True)


def _release(rule: Rule, c: Contact) -> Verdict:
    early = _door_push(rule, c)
    if early is not None:
        return early
    if not c.moved or c.uncovered != rule.target or c.target == rule.target:
        return 0  # not leaving a target cell (or leaving one for another)
    # a cell the crate now covers keeps its state (the crate hides it): only visible ones count
    gone = c.gone_before.get(rule.doors or "", frozenset()) - {c.to}
    if not gone:
        return 0
    return 1 if gone <= c.appeared else -1


_JUDGES: dict[RuleKind, Callable[[Rule, Contact], Verdict]] = {
    RuleKind.GOAL: _walk_rule("goal", state_free=True),
    RuleKind.PASSABLE: _walk_rule("moved", state_free=True),
    RuleKind.BLOCKS: _walk_rule("blocked", state_free=False),
    RuleKind.PICKUP: _walk_rule("picked_up", state_free=False),
    RuleKind.OPENS: _walk_rule("opened", state_free=False),
    RuleKind.PUSHABLE: _pushable,
    RuleKind.SLIDES: _slides,
    RuleKind.PUSH: _push,
    RuleKind.PRESS: _press,
    RuleKind.PRESS_ALL: _press_all,
    RuleKind.RELEASE: _release,
}


def evidence(rule: Rule, contact: Contact) -> Verdict:
    """+1 if ``contact`` confirms ``rule``, -1 if it contradicts it, 0 if it says nothing."""
    return _JUDGES[rule.kind](rule, contact)


_WALK_KINDS: dict[str, RuleKind] = {
    "moved": RuleKind.PASSABLE,
    "goal": RuleKind.GOAL,
    "blocked": RuleKind.BLOCKS,
    "picked_up": RuleKind.PICKUP,
    "opened": RuleKind.OPENS,
}


def induce(contact: Contact) -> list[Rule]:
    """The rules ``contact`` is evidence for (each one judges +1 on it)."""
    c = contact
    if c.kind == "walk":
        kind = _WALK_KINDS.get(c.outcome)
        if kind is None:
            return []  # pushed / stuck: the push contact carries the information
        carrying = c.carrying if kind in (RuleKind.BLOCKS, RuleKind.OPENS) else None
        if kind is RuleKind.OPENS and carrying is None:
            return []
        return [Rule(kind=kind, colour=c.colour, carrying=carrying)]
    if c.target == "edge":
        return []
    if c.moved:
        if c.target is None:
            out = [Rule(kind=RuleKind.PUSHABLE, colour=c.colour)]
        else:
            out = [Rule(kind=RuleKind.SLIDES, colour=c.colour, target=c.target)]
        out += _door_rules(c)
        return out
    if c.target is None:
        return []
    return [
        Rule(
            kind=RuleKind.PUSH,
            colour=c.colour,
            target=c.target,
            carrying=c.carrying,
            becomes=c.becomes,
            target_becomes=c.target_becomes,
            target_disappears=c.target_disappears,
            loses_key=c.loses_key,
        )
    ]


def _door_rules(c: Contact) -> list[Rule]:
    """Door rules a sliding push suggests. The plain press rule is only suggested where the
    target colour has one cell (with more, only covering the last one opens the doors)."""
    out: list[Rule] = []
    target = c.target
    if target is not None and c.vanished:
        none: frozenset[Pos] = frozenset()
        cells = c.visible_before.get(target, none) | c.covered_before.get(target, none)
        for colour, doors in sorted(c.visible_before.items()):
            if not doors or not doors <= c.vanished:
                continue
            if c.covers_all:
                out.append(Rule(kind=RuleKind.PRESS_ALL, colour=c.colour, target=target,
                                doors=colour))  # fmt: skip
            if len(cells) == 1:
                out.append(Rule(kind=RuleKind.PRESS, colour=c.colour, target=target, doors=colour))
    if c.uncovered is not None and c.target != c.uncovered and c.appeared:
        for colour in sorted(c.gone_before):
            out.append(Rule(kind=RuleKind.RELEASE, colour=c.colour, target=c.uncovered,
                            doors=colour))  # fmt: skip
    return [r for r in out if evidence(r, c) == 1]
