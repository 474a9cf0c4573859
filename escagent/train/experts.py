"""The experts whose choices the planner learns: each picks an option of the turn's menu.

An expert sees the real environment and the menu the planner is offered, and answers with the
option it would take and a short reason built from its own plan:

* ``explorer``: the explorer's survey (:class:`~escagent.planning.probes.TestOrder` over the
  verified rules of its own memory, which the episode's steps verify, through the explorer
  agent's loop :func:`~escagent.planning.test_loop.next_plan`), followed through the menu as the
  explorer walks a plan (:mod:`escagent.planning.follow`: the option making the next interaction
  exactly, else a step of the way to it). A walk or push test that showed nothing is asked again
  elsewhere (:meth:`~escagent.planning.probes.TestOrder.showed_nothing`, as the explorer does).
  What it relies on is what its memory verified, so an episode is trusted when it reached the
  goal and no verified rule was retracted.
* ``oracle``: the true dynamics: each option is simulated and scored by its steps plus the
  proven-shortest remaining plan (:func:`~escagent.planning.oracle.solve`); the cheapest wins
  (ties: the lower number). It relies on the level's true rules, which the environment executes.

Experts are looked up by name in :data:`EXPERTS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from escagent.env import EscGridEnv
from escagent.memory import Memory
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot as percept
from escagent.planning.believed import Belief, Found, Geometry, Model, Move, Situation
from escagent.planning.follow import menu_option, plan_states, resume_at
from escagent.planning.menu import Menu
from escagent.planning.probes import TestOrder
from escagent.planning.test_loop import next_plan
from escagent.reporting.state import snapshot
from escagent.types import Event

#: Exact-search budget of the oracle's scoring of one option (configurations).
ORACLE_CONFIGS = 20_000


@dataclass(frozen=True)
class Pick:
    """An expert's choice: the option number and the reason it gives."""

    number: int
    reasoning: str


class Expert(Protocol):
    """What the teacher asks of an expert during one episode."""

    name: str

    def choose(self, env: EscGridEnv, menu: Menu) -> Pick | None:
        """The option to take now (None: the expert has no option on this menu)."""
        ...

    def observe(self, step: int, events: list[Event]) -> None:
        """See an executed step's events (after the step)."""
        ...

    def overridden(self) -> None:
        """Another option ran instead of its last pick (noise injection, or a learner that
        chose otherwise): forget what choosing it assumed would run."""
        ...

    def relied_on(self) -> list[str]:
        """The rules the expert's choices relied on (for the record)."""
        ...

    def trusted(self) -> bool:
        """Whether everything it relied on held (checked at the end of a successful episode)."""
        ...


class ExplorerExpert:
    """The explorer's next interaction through the menu (see the module docstring)."""

    name = "explorer"

    def __init__(self, env: EscGridEnv) -> None:
        self.mem = Memory.open(":memory:", "train-explorer")
        self.mem.start_episode(env.level, 0)
        self.order = TestOrder()
        self.geo = Geometry.of(env.width, env.height)
        self.env = env
        self.retracted: list[str] = []
        self._before = percept(env)
        #: The test run by the last choice (situation, state before, move), judged next turn.
        self._ran: tuple[Situation, Belief, Move] | None = None
        #: The plan being followed: the rules it was made with, the plan, its states.
        self._plan: tuple[frozenset[Any], Found, list[Belief]] | None = None
        #: The test the last pick marked tried (undone when another option ran instead).
        self._assumed: Situation | None = None

    def choose(self, env: EscGridEnv, menu: Menu) -> Pick | None:
        snap = percept(env)
        belief = Belief.of(snap)
        model = Model(self.geo, Knowledge.of(self.mem.verified()))
        if self._ran is not None:  # the test chosen last turn ran: did it show anything?
            key, before, move = self._ran
            self._ran = None
            self.order.showed_nothing(model, key, before, move, belief)
        self._assumed = None
        found, i = self._resume(model, belief)
        if found is None:
            return None
        move = found.moves[i]
        picked = menu_option(menu, snapshot(env), model, move)
        if picked is None:
            return None
        number, exact = picked
        if exact and i == len(found.moves) - 1:
            self._plan = None  # its last interaction runs now: replan from what it shows
            if found.key is not None and not found.goal:
                if found.key not in self.order.tried:
                    self._assumed = found.key
                self.order.tried.add(found.key)  # the test itself runs now
                self._ran = (found.key, belief, move)
        if found.goal:
            why = "The verified rules give a way to the goal: follow it."
        elif found.key is not None:
            why = f"Test next: {found.key.text}."
        else:
            why = "Prepare the next test."
        left = len(found.moves) - i
        if not exact:
            why = why[:-1] + " (a step on the way to the next interaction)."
        elif left > 1:
            why = why[:-1] + f" ({left} interactions; this is the first)."
        return Pick(number, why)

    def _resume(self, model: Model, belief: Belief) -> tuple[Found | None, int]:
        """The plan being followed and the index of its next move (the rest of the last plan
        while the agent is on it and the memory unchanged, as the explorer walks a whole plan),
        else a new plan: the next test, else the goal (:func:`~escagent.planning.test_loop.
        next_plan`, the explorer agent's loop)."""
        if self._plan is not None and self._plan[0] == model.k.rules:
            _, plan, states = self._plan
            i = resume_at(states, plan, model, belief)
            if i is not None:
                return plan, i
        found = next_plan(self.order, model, belief, self.order.next_test)
        path = plan_states(belief, found) if found is not None else None
        self._plan = None if found is None or path is None else (model.k.rules, found, path)
        return found, 0

    def observe(self, step: int, events: list[Event]) -> None:
        for change in self.mem.observe(events, self._before, step=step):
            if change.new == "retracted":
                self.retracted.append(change.rule)
        self._before = percept(self.env)

    def overridden(self) -> None:
        if self._assumed is not None:  # the test it picked did not run: still wanted
            self.order.tried.discard(self._assumed)
        self._assumed, self._ran = None, None

    def relied_on(self) -> list[str]:
        return [rule.text for rule in self.mem.world_model_rules()]

    def trusted(self) -> bool:
        return not self.retracted


class OracleExpert:
    """The cheapest option under the true dynamics (see the module docstring)."""

    name = "oracle"

    def __init__(self, env: EscGridEnv) -> None:
        self.env = env

    def choose(self, env: EscGridEnv, menu: Menu) -> Pick | None:
        from escagent.planning.oracle import solve
        from escagent.planning.simulator import from_env, run

        world, state = from_env(env)
        best: tuple[int, int, int] | None = None  # (total, number, steps after)
        for number, option in enumerate(menu.options, 1):
            actions = [s.action for s in option.steps]
            states = run(world, state, actions)
            reached = next((i for i, s in enumerate(states) if world.is_goal(s)), None)
            if reached is not None:
                total, after = reached + 1, 0
            else:
                plan = solve(
                    world, states[-1] if states else state, max_configs=ORACLE_CONFIGS, beam=1
                )
                if not plan.solved or plan.steps is None:
                    continue
                total, after = len(actions) + plan.steps, plan.steps
            if best is None or total < best[0]:
                best = (total, number, after)
        if best is None:
            return None
        total, number, after = best
        why = (
            "This reaches the goal."
            if after == 0
            else f"The shortest way to the goal starts here: {after} more steps after it."
        )
        return Pick(number, why)

    def observe(self, step: int, events: list[Event]) -> None:
        """The oracle needs no observations: it knows the level."""

    def overridden(self) -> None:
        """The oracle keeps no plan: each turn is scored afresh from the state."""

    def relied_on(self) -> list[str]:
        from escagent.memory.gold import gold_rules

        return [rule.text for rule in gold_rules(self.env.level)]

    def trusted(self) -> bool:
        return True


#: Experts by name.
EXPERTS: dict[str, Callable[[EscGridEnv], Expert]] = {
    "explorer": ExplorerExpert,
    "oracle": OracleExpert,
}
