"""``oracle``: the shortest plan over the true dynamics, executed in the real environment.

It sees everything (the full state, the rules) and plans once with
:func:`escagent.planning.oracle.solve`; its step count is the denominator of every steps/optimal
figure. The record's ``oracle`` (:class:`~escagent.types.OracleFacts`) says whether the plan is
proven optimal, the proven lower bound and the search time, so a report never passes an upper
bound off as the optimum.
"""

from __future__ import annotations

from escagent.actor import play
from escagent.episode import Episode, Played
from escagent.planning.oracle import DEFAULT_BEAM, DEFAULT_MAX_CONFIGS, Plan, solve
from escagent.planning.simulator import from_env
from escagent.types import OracleFacts, TurnRecord

from .base import EpisodeAgent


class OracleAgent(EpisodeAgent):
    """Plans a shortest action sequence with full knowledge, then plays it.

    Args:
        max_steps: the environment's step limit (default: the level's); the plan must fit in it.
        max_configs: the exact search's budget (see :func:`escagent.planning.oracle.solve`).
        beam: the width of the fallback beam search past that budget.
        prove: settle the beam's plan with an exact search however long it takes.
    """

    name = "oracle"

    def __init__(
        self,
        max_steps: int | None = None,
        max_configs: int = DEFAULT_MAX_CONFIGS,
        beam: int = DEFAULT_BEAM,
        prove: bool = False,
    ) -> None:
        if max_configs < 1 or beam < 1:
            raise ValueError("max_configs and beam must be at least 1")
        self.max_steps = max_steps
        self.max_configs = max_configs
        self.beam = beam
        self.prove = prove

    def play(self, episode: Episode) -> Played:
        world, state = from_env(episode.env)
        plan = solve(world, state, max_configs=self.max_configs, beam=self.beam, prove=self.prove)
        outcome = play(episode.env, plan.actions or [])
        executed, completed = outcome.actions, outcome.terminated
        error = None
        if plan.actions is None:
            error = f"the oracle found no plan: {plan.reason}"
        elif not completed:  # the simulator and the environment disagree: a bug, say so loudly
            error = "the oracle's plan did not reach the goal in the environment"
        episode.add_turn(
            TurnRecord(
                index=0,
                requested=list(plan.actions or []),
                actions=executed,
                events=list(outcome.events),
                report=plan.reason,
            )
        )
        return Played(
            completed=completed,
            actions=executed,
            plan=_describe(plan),
            config={"max_configs": self.max_configs, "beam": self.beam, "prove": self.prove},
            error=error,
            oracle=OracleFacts(
                optimal=plan.optimal and plan.solved,
                lower_bound=plan.lower_bound,
                search_seconds=round(plan.seconds, 4),
                configurations=plan.configurations,
                reason=plan.reason,
            ),
        )


def _describe(plan: Plan) -> str:
    """The plan line of the record: its length, and whether that length is proven shortest."""
    if not plan.solved:
        return ""
    if plan.optimal:
        return f"oracle plan of {plan.steps} steps (proven shortest)"
    return (
        f"oracle plan of {plan.steps} steps (not proven shortest: no plan has fewer than "
        f"{plan.lower_bound} steps)"
    )
