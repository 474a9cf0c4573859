"""The closed Planner-Actor-Reporter loop, readable in one screen.

Each turn: the reporter describes the state, the planner (an LLM) proposes the next chunk of
actions (or picks options of the turn's menu), the action interface validates them and runs them
through the actor, which stops at the first surprise (what the interface rejects is told back), and
the reporter turns the events into the feedback the next turn reads. The loop ends at the goal or
when a budget (environment steps, LLM calls, tokens) runs out. Agent-specific behaviour (the
discovery agent's memory) hangs on :class:`LoopHooks` (a protocol; the feedback agent's hooks give
the plain loop).
"""

from __future__ import annotations

from typing import Protocol

from escagent.env import EscGridEnv
from escagent.episode import Episode, Played
from escagent.history import History
from escagent.planner import Decision, Planner, PromptParts
from escagent.planning.colour_beliefs import BelievedWorld
from escagent.planning.interface import ActionInterface
from escagent.planning.menu import Menu
from escagent.reporting import Reporter
from escagent.types import Budgets, Event, TurnRecord


class LoopHooks(Protocol):
    """The loop's extension points: what an agent adds to the plain loop. The feedback agent's
    implementation is :class:`escagent.agents.feedback.FeedbackHooks`, the discovery agent's
    :class:`escagent.agents.discovery.DiscoveryHooks`."""

    def believed(self) -> BelievedWorld:
        """The believed world the action interface plans over (what ``skills`` may walk, what
        the ``choices`` menu offers)."""
        ...

    def world_model(self) -> str:
        """The prompt's world-model slot."""
        ...

    def extra(self, env: EscGridEnv, reporter: Reporter, menu: Menu | None = None) -> str:
        """Extra prompt sections (the discovery agent lists unknown colours and hypotheses, and
        the explorer's next safe test); ``menu``: this turn's ``choices`` menu, if any."""
        ...

    def on_decision(self, turn: int, decision: Decision, step: int) -> list[str]:
        """See the planner's decision; return notes to tell the planner (e.g. rejected rules)."""
        ...

    def on_step(self, step: int, events: list[Event]) -> None:
        """See every executed step's events (the discovery agent verifies rules here)."""
        ...

    def finish(self, played: Played) -> None:
        """Add agent-specific results to the finished episode (``played``'s typed fields,
        ``played.extra`` for anything else)."""
        ...


def run_loop(
    episode: Episode,
    planner: Planner,
    interface: ActionInterface,
    *,
    budgets: Budgets,
    reporter: Reporter,
    hooks: LoopHooks,
    history: History,
) -> Played:
    """Play one episode in ``episode.env`` (already reset); see the module docstring."""
    env = episode.env
    actions: list[int] = []
    completed = False
    stop = "the goal was reached"
    while not completed:
        left = budgets.left(
            env.step_count, episode.llm_calls, episode.input_tokens + episode.output_tokens
        )
        if min(left.values()) <= 0:
            stop = "budget exhausted: " + ", ".join(k for k, v in left.items() if v <= 0)
            break
        offer = interface.offer(env, hooks.believed(), reporter.mode)
        parts = PromptParts(
            hooks.world_model(),
            reporter.describe(env, coordinates_note=False),
            history.render(),
            _budget_text(left),
            hooks.extra(env, reporter, offer.menu),
            offer.text,
        )
        decision = planner.decide(parts, offer.item_type)
        notes = hooks.on_decision(len(episode.turns), decision, env.step_count)
        outcome, invalid = interface.play(
            decision.actions,
            env,
            hooks.believed,
            offer,
            max_steps=left["env_steps"],
            on_step=hooks.on_step,
        )
        if decision.call.error:
            invalid.insert(
                0,
                f"your reply could not be used ({decision.call.error_kind}: "
                f"{decision.call.error}); reply with the JSON object asked for",
            )
        report = reporter.report(outcome.steps, env)
        if outcome.stopped_early:
            report += f"\nThe chunk stopped early: {outcome.stopped_early}."
        turn = TurnRecord(
            index=len(episode.turns),
            call=decision.call,
            reasoning=decision.reasoning,
            requested=interface.describe_items(decision.actions, offer),
            actions=outcome.actions,
            events=list(outcome.events),
            report=report,
            invalid=invalid + notes,
            stopped_early=outcome.stopped_early,
        )
        actions += outcome.actions
        history.add(turn)
        episode.add_turn(turn)
        completed = outcome.terminated
        if outcome.truncated:
            stop = "the episode's step limit was reached"
            break
    played = Played(
        completed=completed,
        actions=actions,
        plan=episode.turns[-1].reasoning if episode.turns else "",
        budgets=budgets.model_dump(),
        stop_reason=stop,
    )
    hooks.finish(played)
    return played


def _budget_text(left: dict[str, int]) -> str:
    return (
        f"{left['env_steps']} environment steps, {left['llm_calls']} replies and "
        f"{left['tokens']} tokens left."
    )
