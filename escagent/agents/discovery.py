"""``discovery``: the closed loop plus a verified memory that becomes the world model.

The planner sees the discovered world model (sentences of the rules the environment verified, in the
slot where the thesis put its gold NLWM), which colours are still unknown, and which hypotheses are
untested; it may propose rules with the test it intends. Every executed step's events go to the
memory's verifier: only the environment moves a rule to "verified" or "retracted", never the model's
say-so. An exploration budget bounds how long the agent tests before it is told to exploit. The
memory (a SQLite file) carries across episodes and levels: run lvl_1, then lvl_3, ... with the same
``memory_db``/``memory`` and the later episodes start with what the earlier ones verified.

With ``advice`` (default on), the planner also reads what the LLM-free explorer would test next
from where it is (:class:`escagent.planning.advice.Advisor`: the explorer's test order, crate
guard and safety check over the verified rules), each turn in a ``[Safe experiment]`` section
(``prompts/loop/advice.txt``, with the ``choices`` menu's option for its first interaction), and
the criteria of a safe experiment in its system message (``prompts/loop/safe_experiments.txt``).
"""

from __future__ import annotations

import uuid
from typing import Any

from pydantic import Field

from escagent.env import EscGridEnv
from escagent.episode import Played
from escagent.loop import LoopHooks
from escagent.memory import Memory
from escagent.memory.gold import level_colours
from escagent.memory.percept import snapshot
from escagent.memory.rules import EXAMPLES, RuleSyntaxError
from escagent.planner import Decision
from escagent.planning.actions import BelievedWorld
from escagent.planning.advice import Advice, Advisor
from escagent.planning.menu import Menu
from escagent.prompts import render
from escagent.reporting import Reporter
from escagent.types import Event

from .feedback import FeedbackAgent
from .llm_common import believed_from_rules
from .memory_place import MemoryPlace
from .options import LoopOptions

EXPLORE_ADVICE = (
    "\nYou learn what colours do only by trying them: the world model below lists the rules the "
    "environment has verified so far. While exploration budget is left, test unknown colours "
    "(walk into them; push pushable cells into other colours) and propose hypotheses in the rule "
    "syntax, e.g. " + "; ".join(EXAMPLES[:6]) + ". When the world model explains how to reach the "
    "goal, or the exploration budget is spent, go for the goal."
)


class DiscoveryHooks:
    """Connects the loop to a :class:`~escagent.memory.Memory` for one episode (implements
    :class:`~escagent.loop.LoopHooks`)."""

    def __init__(
        self, memory: Memory, env: EscGridEnv, explore_steps: int, advice: bool = False
    ) -> None:
        self.memory = memory
        self.env = env
        self.explore_steps = explore_steps
        self.advisor = Advisor(env.width, env.height) if advice else None
        #: Per turn: the advice given (for the record and the tests).
        self.advice: list[Advice] = []
        self.colours = level_colours(env.level)
        self.calls = 0
        self.verified: list[str] = []
        self.retracted: list[str] = []
        self._before = snapshot(env)

    def world_model(self) -> str:
        text = self.memory.world_model_text()
        return text or "Nothing verified yet: no rule about any colour is known."

    def extra(self, env: EscGridEnv, reporter: Reporter, menu: Menu | None = None) -> str:
        unknown = self.memory.unknown_colours(self.colours)
        untested = [r.rule for r in self.memory.untested_hypotheses()][:6]
        left = self.explore_steps - env.step_count
        lines = ["[Exploration]"]
        lines.append("Colours with no verified rule yet: " + (", ".join(unknown) or "none") + ".")
        lines.append("Untested hypotheses: " + ("; ".join(untested) or "none") + ".")
        lines.append(
            f"Exploration budget: {left} steps left."
            if left > 0
            else "Exploration budget spent: use what the world model says to reach the goal."
        )
        return "\n".join(lines) + "\n" + self._advice(env, menu)

    def _advice(self, env: EscGridEnv, menu: Menu | None) -> str:
        """The ``[Safe experiment]`` section (empty without an advisor)."""
        if self.advisor is None:
            return ""
        snap = snapshot(env)
        advice = self.advisor.advise(snap, self.memory.verified())
        self.advice.append(advice)
        option = self.advisor.option(menu, snap, advice) if menu is not None else None
        return render("loop/advice", plan=advice.plan_text(option), unsafe=advice.unsafe_text())

    def on_decision(self, turn: int, decision: Decision, step: int) -> list[str]:
        self.calls += 1
        notes = []
        for hypothesis in decision.hypotheses:
            try:
                self.memory.propose(hypothesis.rule, source="planner", test=hypothesis.test)
            except RuleSyntaxError as err:
                notes.append(f"hypothesis {hypothesis.rule!r} is not a rule: {err.reason}")
        return notes

    def on_step(self, step: int, events: list[Event]) -> None:
        if self.advisor is not None:
            self.advisor.saw(events)
        changes = self.memory.observe(events, self._before, step=step, llm_calls=self.calls)
        for change in changes:
            if change.new == "verified":
                self.verified.append(change.rule)
            elif change.new == "retracted":
                self.retracted.append(change.rule)
        self._before = snapshot(self.env)

    def believed(self) -> BelievedWorld:
        return believed_from_rules(self.memory.world_model_rules())

    def finish(self, played: Played) -> None:
        played.discoveries, played.retracted = self.verified, self.retracted
        played.memory_result = self.memory.result(self.env.level)
        played.extra["run_id"] = self.memory.run_id  # the memory's provenance id of this episode
        if self.advisor is not None:
            played.extra["advised_tests"] = [a.test for a in self.advice if a.kind == "test"]


class DiscoveryOptions(LoopOptions):
    """The discovery agent's options: the loop's, plus its memory."""

    memory_db: str | None = Field(
        None,
        description="the SQLite file, ``global`` (the user's shared memory), ``:memory:`` (a "
        "private in-memory database this agent object carries across its episodes), or none "
        "(default): $ESCAGENT_MEMORY_DB if set, else that private one.",
    )
    memory: str = Field("default", description="the named memory (namespace) to read and write.")
    start_from: str | None = Field(
        None,
        description="``NAME`` or ``NAME@VERSION``: when ``memory`` is still empty, start it from "
        "that memory's world model (now, or as it was at that version).",
    )
    explore_steps: int = Field(
        120,
        description="environment steps the agent may spend testing before it is told to exploit.",
    )
    advice: bool = Field(
        True,
        description="each turn, show the planner the test the LLM-free explorer would run next "
        "from its state (its test order, crate guard and safety check over the verified rules), "
        "with the tests found unsafe there, and state the safe-experiment criteria in the system "
        "message.",
    )


class DiscoveryAgent(FeedbackAgent):
    """The feedback loop with a persistent, environment-verified memory; its options are
    :class:`DiscoveryOptions` (the loop's and the memory's, no ``nlwm``: the memory is the world
    model)."""

    name = "discovery"
    Options = DiscoveryOptions

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        o = self.options
        assert isinstance(o, DiscoveryOptions)
        self.memory_db = o.memory_db
        self.place = MemoryPlace(o.memory_db)
        self.memory_name = o.memory
        self.start_from = o.start_from
        self.explore_steps = o.explore_steps
        self.advice = o.advice

    @property
    def memory_location(self) -> str:
        """Where this agent's memory lives, in one line."""
        return self.place.describe(self.memory_name)

    def extra_instructions(self) -> str:
        if self.advice:
            return EXPLORE_ADVICE + "\n" + render("loop/safe_experiments")
        return EXPLORE_ADVICE

    def hooks(self, env: EscGridEnv) -> LoopHooks:
        memory = Memory.open(
            self.place.db(),
            self.memory_name,
            start_from=self.start_from,
            run_id=uuid.uuid4().hex[:12],
            level=env.level.name,
        )
        memory.start_episode(env.level)
        return DiscoveryHooks(memory, env, self.explore_steps, self.advice)
