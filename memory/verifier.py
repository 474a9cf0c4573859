"""The verifier: only the environment decides whether a rule holds.

Every environment step goes through :meth:`Verifier.observe` with its typed events and the state
before it. The step's contacts (:mod:`~escagent.memory.percept`) are judged against every rule the
memory holds and against the rules they suggest (:mod:`~escagent.memory.induction`); the evidence
is stored with its run, level, episode and step, and statuses move by the :class:`Policy` (a
hypothesis becomes a discovery after ``confirm_after`` confirmations and no contradiction; a
discovery is retracted after ``retract_after`` contradictions).

:meth:`Verifier.propose` records a planner's hypothesis (and the test it intends) as something to
check; proposing a rule, however often, never changes its status.
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from typing import Any

from escagent.types import Event, Snapshot

from .induction import evidence, induce
from .percept import Contact, contacts
from .records import Policy, Provenance, RuleRecord, StatusChange
from .rules import Rule, parse_rule
from .store import DEFAULT_MEMORY, MemoryStore


def new_run_id() -> str:
    """A short random run id for provenance."""
    return uuid.uuid4().hex[:12]


def judge(
    contacts_: Sequence[Contact], held: Sequence[Rule]
) -> tuple[list[Rule], list[tuple[Rule, int, str]]]:
    """The rules to create (induced, not yet held) and the evidence (rule, sign, detail) that the
    contacts give for held and induced rules."""
    held_set = set(held)
    induced: list[Rule] = []
    for c in contacts_:
        for rule in induce(c):
            if rule not in held_set and rule not in induced:
                induced.append(rule)
    items: list[tuple[Rule, int, str]] = []
    for rule in [*held, *induced]:
        for c in contacts_:
            sign = evidence(rule, c)
            if sign:
                items.append((rule, sign, c.describe()))
    return induced, items


class Verifier:
    """Judges steps against one memory of a store and records what it finds.

    Args:
        store: the memory database.
        memory: the memory's name (created on first write).
        policy: verification thresholds (default: verify after one confirmation, retract after
            one contradiction).
        run_id: provenance of everything this verifier records (default: a random id).
        level: the level being played (provenance; also settable per call).
        induce: create hypotheses from events (off: only check rules the memory already holds).
    """

    def __init__(
        self,
        store: MemoryStore,
        memory: str = DEFAULT_MEMORY,
        *,
        policy: Policy | None = None,
        run_id: str | None = None,
        level: str = "",
        induce: bool = True,
    ) -> None:
        self.store = store
        self.memory = memory
        self.policy = policy or Policy()
        self.run_id = run_id or new_run_id()
        self.level = level
        self.induce = induce

    def observe(
        self,
        step_events: Sequence[Event | Mapping[str, Any]],
        state: Snapshot,
        run_id: str | None = None,
        episode: int | None = None,
        step: int | None = None,
        *,
        llm_calls: int | None = None,
        level: str | None = None,
    ) -> list[StatusChange]:
        """Judge one step: ``step_events`` is ``info["events"]`` of the step, ``state`` the
        snapshot taken *before* it (:func:`escagent.memory.snapshot`). Returns the rules whose
        status changed (new discoveries have ``new == "verified"``)."""
        found = contacts(step_events, state)
        if not found:
            return []
        where = Provenance(
            run_id=run_id or self.run_id,
            level=level if level is not None else self.level,
            episode=episode,
            step=step,
            llm_calls=llm_calls,
        )

        def judged(held: list[Rule]) -> tuple[list[Rule], list[tuple[Rule, int, str]]]:
            created, items = judge(found, held)
            if not self.induce:
                keep = set(held)
                return [], [item for item in items if item[0] in keep]
            return created, items

        return self.store.record_with(self.memory, judged, where, self.policy)

    def propose(
        self,
        rule: Rule | str,
        source: str = "planner",
        test: str = "",
        *,
        episode: int | None = None,
        step: int | None = None,
    ) -> RuleRecord:
        """Record a hypothesis to test (raises :class:`~escagent.memory.rules.RuleSyntaxError`
        for text outside the vocabulary). Its status is left as it is."""
        parsed = parse_rule(rule) if isinstance(rule, str) else rule
        where = Provenance(run_id=self.run_id, level=self.level, episode=episode, step=step)
        return self.store.propose(self.memory, parsed, source, test, where)
