"""The memory's records (rows as pydantic models) and the verification policy.

A rule in a memory has one status:

* ``hypothesis``: proposed (by a planner) or induced, not yet confirmed often enough;
* ``given``: imported from a file; used like a discovery but not yet confirmed here;
* ``verified``: a discovery: confirmed ``confirm_after`` times and never contradicted;
* ``refuted``: contradicted before it was verified;
* ``retracted``: verified, then contradicted (``retract_after`` times).

Statuses change only through evidence from the environment (:func:`next_status`); what a planner
says about a rule never changes it.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

Status = Literal["hypothesis", "given", "verified", "refuted", "retracted"]
STATUSES: tuple[Status, ...] = ("hypothesis", "given", "verified", "refuted", "retracted")
#: Statuses whose rules are in the world model text (given ones until the environment disagrees).
IN_WORLD_MODEL: tuple[Status, ...] = ("verified", "given")


class Policy(BaseModel):
    """When a hypothesis becomes a discovery and when a discovery is retracted."""

    confirm_after: int = Field(default=1, ge=1, description="confirmations needed to verify")
    retract: bool = Field(default=True, description="retract a discovery when contradicted")
    retract_after: int = Field(default=1, ge=1, description="contradictions that retract it")


def next_status(status: Status, confirmations: int, contradictions: int, policy: Policy) -> Status:
    """The status a rule moves to given its evidence counts (pure; the store calls it)."""
    if status == "verified":
        if policy.retract and contradictions >= policy.retract_after:
            return "retracted"
        return "verified"
    if status in ("hypothesis", "given"):
        if contradictions > 0:
            return "refuted"
        if confirmations >= policy.confirm_after:
            return "verified"
    return status


class Provenance(BaseModel):
    """Where a piece of evidence (or a proposal) came from."""

    run_id: str = ""
    level: str = ""
    episode: int | None = None
    step: int | None = None
    llm_calls: int | None = None

    def where(self) -> str:
        """ "step 12 of episode 0 of lvl_1 (run 3f2a)" for causes and tables."""
        parts = []
        if self.step is not None:
            parts.append(f"step {self.step}")
        if self.episode is not None:
            parts.append(f"episode {self.episode}")
        if self.level:
            parts.append(self.level)
        text = " of ".join(parts) or "unknown place"
        return f"{text} (run {self.run_id})" if self.run_id else text


class RuleRecord(BaseModel):
    """One rule of a memory with its status and evidence counts (a ``hypotheses`` row)."""

    memory: str
    rule: str
    kind: str
    colour: str
    sentence: str
    status: Status
    source: str  # "induction", "planner", "import", "fork:<memory>@<version>"
    test: str = ""
    proposals: int = 0
    confirmations: int = 0
    contradictions: int = 0
    created_at: str = ""
    updated_at: str = ""


class DiscoveryRecord(BaseModel):
    """A verified (or since retracted) rule with the provenance of its verification."""

    memory: str
    rule: str
    sentence: str
    status: Literal["verified", "retracted"]
    verified_at: str
    run_id: str = ""
    level: str = ""
    episode: int | None = None
    step: int | None = None
    llm_calls: int | None = None
    confirmations: int = 0
    contradictions: int = 0
    retracted_at: str | None = None
    retracted_where: str | None = None

    def where(self) -> str:
        return Provenance(
            run_id=self.run_id, level=self.level, episode=self.episode, step=self.step
        ).where()


class EvidenceRecord(BaseModel):
    """One confirming (+1) or contradicting (-1) observation of a rule."""

    id: int
    memory: str
    rule: str
    sign: int
    run_id: str = ""
    level: str = ""
    episode: int | None = None
    step: int | None = None
    llm_calls: int | None = None
    detail: str = ""
    created_at: str = ""


class VersionRecord(BaseModel):
    """One version of a memory's world model, with what caused it."""

    memory: str
    version: int
    created_at: str
    change: str  # "added", "retracted", "forgotten", "imported", "forked"
    rules_changed: list[str]
    cause: str
    world_model: str
    rules: list[str]
    run_id: str = ""
    level: str = ""
    episode: int | None = None
    step: int | None = None
    evidence_id: int = 0


class StatusChange(BaseModel):
    """A rule whose status changed, as :meth:`MemoryStore.record` reports it."""

    rule: str
    old: Status | None
    new: Status
    confirmations: int
    contradictions: int
    version: int | None = None

    @property
    def discovered(self) -> bool:
        return self.new == "verified"
