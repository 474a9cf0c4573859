"""``feedback``: the closed Planner-Actor-Reporter loop with no memory across episodes.

The thesis' future work asks whether environment feedback lets an LLM turn rules into action: this
agent gives the model the state, a world model (none, or the thesis' gold NLWM), what its last
actions did and what was rejected, and lets it try again until the goal or a budget runs out. It
shares :class:`~escagent.types.EpisodeRecord` with the single-shot baseline, so the two compare
directly; ``actions`` in the record are always what the environment executed (0/1/2).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

from escagent.backends import CallOptions
from escagent.env import EscGridEnv
from escagent.episode import Episode, Played
from escagent.history import History
from escagent.loop import LoopHooks, run_loop
from escagent.planner import Decision, Planner
from escagent.planning.actions import get_interface
from escagent.planning.colour_beliefs import BelievedWorld
from escagent.planning.menu import Menu
from escagent.reporting import Reporter
from escagent.reporting.terms import check_mode
from escagent.types import Blocked, Budgets, CratePushed, Event, Moved

from .base import EpisodeAgent
from .llm_common import (
    LazyBackend,
    believed_from_rules,
    check_nlwm,
    gold_world_model,
    memory_world_model,
)
from .memory_place import nlwm_source
from .options import FeedbackOptions, LoopOptions


class FeedbackHooks:
    """The feedback agent's :class:`~escagent.loop.LoopHooks`: the plain loop, whose believed
    world (what the ``skills`` path planner may walk over, what the ``choices`` menu offers) is
    what its world model says plus what it saw this episode: colours it walked onto, colours that
    stopped it (nothing beyond them), colours that moved when pushed."""

    def __init__(self, world_model: str = "", believed: BelievedWorld | None = None) -> None:
        self.world_model_text = world_model
        self.base_belief = believed or BelievedWorld()
        self.walked: set[str] = set()
        self.bumped: set[str] = set()
        self.pushed: set[str] = set()

    def believed(self) -> BelievedWorld:
        base = self.base_belief
        return replace(
            base,
            passable=base.passable | self.walked,
            blocked=base.blocked | (self.bumped - self.walked),
            pushable=base.pushable | self.pushed,
        )

    def world_model(self) -> str:
        return self.world_model_text or "None given: find out what the colours do by trying."

    def extra(self, env: EscGridEnv, reporter: Reporter, menu: Menu | None = None) -> str:
        """Extra prompt sections (the discovery agent lists unknown colours and hypotheses)."""
        return ""

    def on_decision(self, turn: int, decision: Decision, step: int) -> list[str]:
        """See the planner's decision; return notes to tell the planner (e.g. rejected rules)."""
        return []

    def on_step(self, step: int, events: list[Event]) -> None:
        """See every executed step's events (the discovery agent verifies rules here)."""
        for event in events:
            if isinstance(event, Moved) and event.entered_colour is not None:
                self.walked.add(event.entered_colour)
            elif isinstance(event, CratePushed):
                self.pushed.add(event.colour)
            elif (
                isinstance(event, Blocked)
                and event.colour is not None
                and event.beyond_object is None
                and event.colour not in self.pushed
            ):
                self.bumped.add(event.colour)

    def finish(self, played: Played) -> None:
        """Add agent-specific results to the finished episode (``played.extra``)."""


class FeedbackAgent(EpisodeAgent):
    """The closed loop without memory; its options are :class:`~.options.FeedbackOptions`
    (keyword arguments, validated; ``escagent run --agent feedback --agent-options`` lists them).
    """

    name = "feedback"
    closed_loop = True
    Options: ClassVar[type[LoopOptions]] = FeedbackOptions

    @property
    def memory_location(self) -> str | None:
        """Where a ``memory:`` world model is read from (the CLI prints it), else None."""
        return nlwm_source(self.nlwm)

    def __init__(self, **options: Any) -> None:
        self.options = self.Options(**options)
        o = self.options
        self.interface = get_interface(o.actions)
        self.nlwm = check_nlwm(getattr(o, "nlwm", "none"))
        self.report_mode = check_mode(o.report)  # fails now rather than mid-episode
        self.backend = LazyBackend(o.backend, o.model, o.backend_options)
        self.budgets = Budgets(
            env_steps=o.env_steps, llm_calls=o.llm_calls, tokens=o.tokens, chunk=o.chunk
        )
        self.history_turns = o.history
        self.call_options = CallOptions(
            temperature=o.temperature,
            max_tokens=o.max_tokens,
            retries=o.retries,
            timeout_s=o.timeout_s,
        )
        self.max_steps = o.max_steps
        self.random_goal = o.random_goal

    def hooks(self, env: EscGridEnv) -> LoopHooks:
        """The loop's extension points for this agent (the discovery agent overrides this)."""
        if self.nlwm == "none":
            return FeedbackHooks()
        if self.nlwm == "gold":
            from escagent.memory.gold import gold_rules

            believed = believed_from_rules(gold_rules(env.level))
            return FeedbackHooks(gold_world_model(env.level), believed)
        from escagent.memory import render_text

        rules = memory_world_model(self.nlwm)
        return FeedbackHooks(render_text(rules), believed_from_rules(rules))

    def extra_instructions(self) -> str:
        return ""

    def prepare(self) -> None:
        """Build the backend (load the model) before the episode's clock starts."""
        self.backend.get()

    def play(self, episode: Episode) -> Played:
        env, seed = episode.env, episode.seed
        hooks = self.hooks(env)
        backend = self.backend.get()
        options = (
            self.call_options
            if seed is None
            else self.call_options.model_copy(update={"seed": seed})
        )
        planner = Planner(
            backend,
            interface_description=self.interface.description,
            item_type=self.interface.item_type_for(env.width, env.height),
            chunk=self.budgets.chunk,
            width=env.width,
            height=env.height,
            options=options,
            extra_instructions=self.extra_instructions(),
            field=self.interface.reply_field,
        )
        played = run_loop(
            episode,
            planner,
            self.interface,
            budgets=self.budgets,
            reporter=Reporter(self.report_mode),
            hooks=hooks,
            history=History(keep_last=self.history_turns),
        )
        played.config = {
            "actions": self.interface.name,
            "nlwm": self.nlwm,
            "report": self.report_mode,
            "backend": backend.name,
            "model": backend.model,
            "call_options": options.model_dump(mode="json"),
            "history": self.history_turns,
        }
        return played
