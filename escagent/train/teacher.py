"""An expert playing through the real closed loop, as the planner's backend.

The teacher is a :class:`~escagent.backends.base.Backend`: the feedback or discovery agent runs
its ordinary loop (reporter, history, world-model slot, ``choices`` menu, budgets) and asks the
teacher for each reply, exactly as it would ask the embedded model. The agent's interface is an
:class:`ExpertChoices`, the ``choices`` interface that also shows the expert the turn's menu and
every executed step. So each recorded prompt is byte for byte what the LLM would be sent in that
situation, and the recorded reply is the JSON text picking the expert's option, keys in the order
llama.cpp's grammar writes them (:func:`reply_text`).
"""

from __future__ import annotations

import json
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from escagent.actor import StepHook
from escagent.backends import Backend, BackendError, CallOptions, ChatMessage, Generation
from escagent.backends.scripted import estimate_tokens
from escagent.env import EscGridEnv
from escagent.planning.choices import ChoicesInterface
from escagent.planning.colour_beliefs import BelievedWorld
from escagent.planning.interface import BeliefSource, ChunkResult, Offer
from escagent.reporting.terms import ReportMode
from escagent.types import Event

from .experts import Expert

if TYPE_CHECKING:
    from escagent.agents.base import Agent


class ExpertStuck(BackendError):
    """The expert has no option on this turn's menu: the episode is dropped from the data."""


def reply_text(choice: int, reasoning: str) -> str:
    """The one-choice reply as the embedded model writes it under its grammar: llama.cpp gets
    the schema with sorted keys and writes required properties first, then optional ones in that
    order (``hypotheses`` is optional and left out)."""
    return json.dumps({"choice": choice, "reasoning": reasoning})


@dataclass
class Recorded:
    """One decision: the exact messages, the reply text, and what it chose from how many
    (``ran``: the option that ran instead of the expert's, when noise replaced it)."""

    messages: list[ChatMessage]
    reply: str
    choice: int
    options: int
    ran: int | None = None


@dataclass
class Slot:
    """What the teacher knows about the current turn (filled by :class:`ExpertChoices`, which
    builds the expert with ``factory`` from the episode's environment at its first turn)."""

    factory: Callable[[EscGridEnv], Expert]
    expert: Expert | None = None
    env: EscGridEnv | None = None
    offer: Offer | None = None
    decisions: list[Recorded] = field(default_factory=list)


class ExpertChoices(ChoicesInterface):
    """The ``choices`` interface, also telling the slot's expert the menu and every step."""

    def __init__(self, slot: Slot, limit: int | None = None) -> None:
        super().__init__(limit)
        self.slot = slot

    def offer(self, env: EscGridEnv, believed: BelievedWorld, mode: ReportMode) -> Offer:
        if self.slot.env is not env:  # the episode's environment, at its first turn
            self.slot.expert = self.slot.factory(env)
        offer = super().offer(env, believed, mode)
        self.slot.env, self.slot.offer = env, offer
        return offer

    def play(
        self,
        items: Sequence[Any],
        env: EscGridEnv,
        believed: BeliefSource,
        offer: Offer,
        *,
        max_steps: int,
        on_step: StepHook | None = None,
    ) -> ChunkResult:
        expert = self.slot.expert

        def both(step: int, events: list[Event]) -> None:
            if on_step is not None:
                on_step(step, events)
            if expert is not None:
                expert.observe(step, events)

        return super().play(items, env, believed, offer, max_steps=max_steps, on_step=both)


def condition_agent(
    agent: str,
    nlwm: str | None,
    slot: Slot,
    backend: Backend,
    *,
    history: int,
    llm_calls: int,
    env_steps: int,
    **call_options: Any,
) -> Agent:
    """The loop agent of a data condition (``agent``, its world-model slot ``nlwm``) as the data
    and the expert iteration run it: the ``choices`` interface one option per reply, shown to the
    slot's expert (:class:`ExpertChoices`), asking ``backend``, no retries or timeout, a private
    memory per episode for the discovery agent whatever the environment says;
    ``call_options``: further agent options (the learner's sampling temperature, its reply
    length)."""
    from escagent.agents import make_agent

    options: dict[str, Any] = dict(
        actions="choices",
        chunk=1,
        history=history,
        backend=backend,
        llm_calls=llm_calls,
        env_steps=env_steps,
        retries=0,
        timeout_s=None,
        **call_options,
    )
    if nlwm is not None:
        options["nlwm"] = nlwm
    if agent == "discovery":
        options["memory_db"] = ":memory:"
    made = make_agent(agent, **options)
    made.interface = ExpertChoices(slot)  # type: ignore[attr-defined]  # the loop agents' field
    return made


#: The reasoning of a reply that noise sent in place of the expert's (never a training reply:
#: the decision is recorded with the expert's).
NOISE_REASONING = "A random other option (exploration noise)."


class TeacherBackend(Backend):
    """Replies with the slot's expert's choice and records every decision.

    With ``noise`` > 0 each turn, with that probability, runs a uniformly drawn other option of
    the menu instead (``rng`` draws; DART-style noise injection) while the decision is still
    recorded with the expert's reply: the episode then visits what follows a departure (the
    history shows an answer that is not the expert's) and the data holds the expert's way back
    from it, which is what a learner needs after its own mistakes.
    """

    name = "expert"
    bound_schemas = True

    def __init__(self, slot: Slot, noise: float = 0.0, rng: random.Random | None = None) -> None:
        if not 0.0 <= noise < 1.0:
            raise ValueError(f"noise is a probability below 1, got {noise}")
        self.slot = slot
        self.model = "expert"
        self.noise = noise
        self.rng = rng or random.Random(0)

    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        slot = self.slot
        if slot.expert is None or slot.env is None or slot.offer is None or slot.offer.menu is None:
            raise ExpertStuck("the teacher runs only under the choices interface with an expert")
        pick = slot.expert.choose(slot.env, slot.offer.menu)
        if pick is None:
            raise ExpertStuck(f"the {slot.expert.name} has no option on this menu")
        count = len(slot.offer.menu)
        text = reply_text(pick.number, pick.reasoning)
        decision = Recorded(list(messages), text, pick.number, count)
        slot.decisions.append(decision)
        if self.noise and count > 1 and self.rng.random() < self.noise:
            decision.ran = self.rng.choice([n for n in range(1, count + 1) if n != pick.number])
            slot.expert.overridden()
            text = reply_text(decision.ran, NOISE_REASONING)
        prompt = "".join(m.content for m in messages)
        return Generation(text, estimate_tokens(prompt), estimate_tokens(text))

    def _identity(self) -> dict[str, Any]:
        return {}


@dataclass
class Labelled:
    """One decision of a learner-driven episode: the learner's reply (what ran) and the expert's
    pick in the same situation (None when the expert had no option there)."""

    messages: list[ChatMessage]
    reply: str
    choice: int | None  # the learner's number (None: its reply named no listed option)
    options: int
    expert: Recorded | None


class LearnerBackend(Backend):
    """The learner (a model backend) drives the episode; the slot's expert labels every turn.

    Each reply is the learner's own text, so the episode is the learner's; before it runs, the
    expert is asked what it would pick in exactly that situation (the same menu and state), which
    is the correction an expert-iteration round trains on where the learner failed.
    """

    name = "learner"
    bound_schemas = True

    def __init__(self, slot: Slot, learner: Backend) -> None:
        self.slot = slot
        self.learner = learner
        self.model = f"learner:{learner.model}"
        self.labelled: list[Labelled] = []

    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        slot = self.slot
        if slot.expert is None or slot.env is None or slot.offer is None or slot.offer.menu is None:
            raise ExpertStuck("the learner runs only under the choices interface with an expert")
        count = len(slot.offer.menu)
        pick = slot.expert.choose(slot.env, slot.offer.menu)
        label = (
            Recorded(list(messages), reply_text(pick.number, pick.reasoning), pick.number, count)
            if pick is not None
            else None
        )
        gen = self.learner._generate(messages, json_schema, options)
        number = _number(gen.text)
        if pick is not None and number != pick.number:
            slot.expert.overridden()  # the learner's option runs (or none), not the expert's
        self.labelled.append(Labelled(list(messages), gen.text, number, count, label))
        return gen

    def _identity(self) -> dict[str, Any]:
        return {"learner": self.learner.name, **self.learner._identity()}


def _number(text: str) -> int | None:
    """The ``choice`` of a reply text, if it is a JSON object with an integer one."""
    try:
        value = json.loads(text)
    except ValueError:
        return None
    choice = value.get("choice") if isinstance(value, dict) else None
    return choice if isinstance(choice, int) and not isinstance(choice, bool) else None
