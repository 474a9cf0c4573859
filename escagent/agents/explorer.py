"""``explorer``: the LLM-free floor for discovery. It tests every unknown interaction, then solves.

It perceives colours only (the grid as colours, what it remembers under crates, what it carries)
and believes only the verified rules of its memory (:class:`escagent.memory.Memory`; a private
in-memory one unless ``memory_db`` is given). Each round it searches its believed world
(:mod:`escagent.planning.believed`) for the cheapest plan, over interactions the memory
predicts, that ends in an interaction it cannot predict (a test): walking into an unknown colour,
pushing a pushable colour into each kind of neighbour, pushing it onto and off a button, carrying
a picked-up object into things. It walks with the path planner
(:func:`escagent.planning.paths.plan_path`), lets the memory verify what happened, and replans.
When nothing is left to test, it plans to the goal with what it learned. Which test comes next is
:class:`escagent.planning.probes.TestOrder`'s decision (``strategy="survey"``) or
:class:`escagent.planning.seeker.Seeker`'s (``strategy="seek"``: goal-directed, safe and
informative tests, the goal plan tried under a hypothesis) or
:class:`escagent.planning.direct.Direct`'s (``strategy="direct"``: the goal as soon as it is
in reach, a hypothetical goal plan through safe tests, the survey's order otherwise).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from escagent.episode import Episode, Played
from escagent.memory import Memory, StatusChange
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.planning.believed import Belief, Found, Geometry, Model, Move, Situation
from escagent.planning.direct import Direct
from escagent.planning.paths import plan_path
from escagent.planning.probes import TestOrder, passable_test
from escagent.planning.seeker import Seeker
from escagent.planning.test_loop import next_plan
from escagent.types import TurnObserver, TurnRecord

from .base import EpisodeAgent
from .memory_place import MemoryPlace


class ExplorerAgent(EpisodeAgent):
    """Systematic tests, verified by the memory, then a plan to the goal.

    Args:
        max_steps: step budget (default: the level's).
        memory_db: memory database to read and write: a file, ``"global"`` (the user's shared
            one), ``":memory:"`` (a private in-memory one this agent object carries across its
            episodes), or None (default): $ESCAGENT_MEMORY_DB if set, else that private one
            (see :mod:`escagent.agents.memory_place`).
        memory: the named memory (namespace) in that database.
        start_from: ``NAME`` or ``NAME@VERSION``: when ``memory`` is still empty, start it from
            that memory's world model (now, or as it was at that version).
        run_id: provenance id of this run (default: random).
        episode: episode index recorded as provenance.
        max_expansions: search budget per plan (believed states expanded).
        strategy: how it chooses tests (:data:`STRATEGIES`). ``survey`` (default): every
            situation the level offers, in the fixed order of
            :class:`~escagent.planning.probes.TestOrder`, then the goal (the thesis-level
            survey: every gold rule one episode can show). ``seek``: goal-directed
            (:class:`~escagent.planning.seeker.Seeker`): only what a goal plan under the
            favourable hypothesis depends on, the most informative safe test per step first,
            the plan tried on the way. ``direct``: goal first
            (:class:`~escagent.planning.direct.Direct`): the goal as soon as the verified rules
            reach it, else a plan under the favourable hypothesis through its first safe test
            when it is no dearer than the verified one, else the survey's next test (fewest
            steps, fewer rules verified).
    """

    name = "explorer"

    def __init__(
        self,
        max_steps: int | None = None,
        memory_db: str | Path | None = None,
        memory: str = "default",
        start_from: str | None = None,
        run_id: str | None = None,
        episode: int = 0,
        max_expansions: int = 3000,
        strategy: str = "survey",
    ) -> None:
        self.max_steps = max_steps
        self.memory_db = memory_db
        self.place = MemoryPlace(memory_db)
        self.memory = memory
        self.start_from = start_from
        self.run_id = run_id
        self.episode = episode
        self.max_expansions = max_expansions
        if strategy not in STRATEGIES:
            raise ValueError(
                f"strategy {strategy!r} is not one of {', '.join(STRATEGIES)} (see --agent-options)"
            )
        self.strategy = strategy

    @property
    def memory_location(self) -> str:
        """Where this agent's memory lives, in one line."""
        return self.place.describe(self.memory)

    def play(self, episode: Episode) -> Played:
        env = episode.env
        mem = self._memory()
        mem.start_episode(env.level, self.episode)
        run = _Run(self, env, mem, episode.add_turn)
        error = run.play()
        extra: dict[str, Any] = {}
        if self.strategy != "survey":  # the survey's records stay as they were
            extra["strategy"] = self.strategy
            unsafe = run.direct if self.strategy == "direct" else run.seeker
            extra["unsafe_tests"] = unsafe.unsafe_seen
        return Played(
            completed=run.completed,
            actions=run.actions,
            plan=" | ".join(run.log),
            config={"memory_db": str(mem.path), "memory": mem.name, "run_id": mem.run_id},
            error=error,
            extra=extra,
            discoveries=run.discovered,
            retracted=run.retracted,
            tests=[k.text for k in run.tested],
            memory_result=mem.result(env.level),
        )

    def _memory(self) -> Memory:
        return Memory.open(
            self.place.db(), self.memory, run_id=self.run_id, start_from=self.start_from
        )


class _Run:
    """One episode of the explorer."""

    def __init__(self, agent: ExplorerAgent, env: Any, mem: Memory, observer: TurnObserver | None):
        self.agent = agent
        self.env = env
        self.mem = mem
        self.observer = observer
        self.geo = Geometry.of(env.width, env.height)
        self.actions: list[int] = []
        self.discovered: list[str] = []
        self.retracted: list[str] = []
        self.order = TestOrder(agent.max_expansions, key_guard=agent.strategy == "direct")
        self.seeker = Seeker()
        self.direct = Direct()
        self.done: set[tuple[Situation, tuple[bytes, bytes, int, str | None], Move]] = set()
        self.tested: list[Situation] = []
        self.turns: list[TurnRecord] = []
        self.log: list[str] = []
        self.completed = False
        self.truncated = False
        self.note = ""  # why the seeker chose the current test (for the turn record)

    # ------------------------------------------------------------------ the loop
    def play(self) -> str | None:
        while not (self.completed or self.truncated):
            belief = Belief.of(snapshot(self.env))
            model = Model(self.geo, Knowledge.of(self.mem.verified()))
            found = self._decide(model, belief)
            if found is None:
                return "no test left and no plan to the goal with what was verified"
            before = len(self.actions)
            self._execute(model, found)
            pre = (found.predicted[-2] if len(found.predicted) > 1 else belief) or belief
            if len(self.actions) == before and found.key is not None and not found.goal:
                self.seeker.banned.add((found.key, pre.key(), found.moves[-1]))
                self.direct.banned.add((found.key, pre.key(), found.moves[-1]))
            elif found.key is not None and not found.goal and not any(found.assumed):
                after = Model(self.geo, Knowledge.of(self.mem.verified()))
                now = Belief.of(snapshot(self.env))
                self.order.showed_nothing(after, found.key, pre, found.moves[-1], now)
        if self.truncated and not self.completed:
            return "step budget used up"
        return None

    def _decide(self, model: Model, belief: Belief) -> Found | None:
        """The next plan, by the agent's strategy; the goal once no test is left; with neither,
        the tests found out of reach before the memory knew what it knows now."""
        strategy = self.agent.strategy
        return next_plan(
            self.order,
            model,
            belief,
            lambda m, b: STRATEGIES[strategy](self, m, b),
            quick_goal=strategy != "direct",  # direct looked for the goal this round already
        )

    def _survey(self, model: Model, belief: Belief) -> Found | None:
        return self.order.next_test(model, belief)

    def _direct(self, model: Model, belief: Belief) -> Found | None:
        """The goal, or a hypothetical goal plan through a safe test, before the fixed order's
        next test (:class:`~escagent.planning.direct.Direct`)."""
        found = self.direct.next(self.order, model, belief)
        if found is not None:
            self.note = self.direct.note
            return found
        return self.order.next_test(model, belief)

    def _seek(self, model: Model, belief: Belief) -> Found | None:
        """The seeker's choice, falling back to the fixed order (with the safety check) when
        no hypothetical goal plan was found."""
        for _ in range(self.seeker.max_bans + 1):
            choice = self.seeker.next(self.geo, model, belief)
            if choice is None:
                break
            found = choice.found
            if found.key is None or (found.goal and not any(found.assumed)):
                return found
            pre = found.predicted[-2] if len(found.predicted) > 1 else belief
            instance = (found.key, (pre or belief).key(), found.moves[-1])
            if instance in self.done:
                self.seeker.banned.add(instance)  # tested there already: ask elsewhere
                continue
            self.done.add(instance)
            self.note = f"{choice.bits:.1f} bits; plan needs " + ", ".join(choice.relevant)
            return found
        fallback = self.seeker.fallback(self.order, model, belief)
        if self.seeker.last_resort:
            self.note = "last resort: every test left may make the level unsolvable"
        return fallback

    # ------------------------------------------------------------------ acting
    def _execute(self, model: Model, found: Found) -> None:
        tests = [s for s in found.assumed if s is not None]
        what = ", ".join(dict.fromkeys(s.text for s in tests)) if tests else None
        if what is None:
            what = found.key.text if found.key else "goal"
        head = ("goal under tests " + what) if found.goal and tests else "goal"
        self.log.append(f"{head if found.goal else 'test ' + what} ({len(found.moves)} moves)")
        reasoning = self.log[-1] + (f"; {self.note}" if self.note else "")
        self.note = ""
        turn = TurnRecord(index=len(self.turns), reasoning=reasoning)
        if found.key is not None and not found.goal and not tests:
            self.order.tried.add(found.key)
            self.tested.append(found.key)
        for i, move in enumerate(found.moves):
            belief = Belief.of(snapshot(self.env))
            if tests and i:  # assumed moves were verified on the way: walk over what they showed
                model = Model(self.geo, Knowledge.of(self.mem.verified()))
            passable = passable_test(model, belief)
            x, y = self.env.agent_pos
            leg = plan_path(
                (int(x), int(y), int(self.env.agent_dir)),
                [self.geo.xy(move.cell)],
                passable,
                self.geo.width,
                self.geo.height,
                face=move.d,
                enter_last=False,
            )
            if not leg.ok or leg.actions is None:
                turn.invalid.append(f"no path to {self.geo.xy(move.approach)}: {leg.reason}")
                break
            for action in [*leg.actions, 2]:
                self._step(action, turn)
                if self.completed or self.truncated:
                    break
            if self.completed or self.truncated:
                break
            assumed = found.assumed[i] if i < len(found.assumed) else None
            if assumed is not None:
                self.order.tried.add(assumed)
                self.tested.append(assumed)
            expected = found.predicted[i]
            if expected is None or Belief.of(snapshot(self.env)).key() != expected.key():
                break  # a test, or a surprise: replan from what is seen now
        self.turns.append(turn)
        if self.observer is not None:
            self.observer(turn)

    def _step(self, action: int, turn: TurnRecord) -> None:
        _, _, terminated, truncated, info = self.mem.step(
            self.env, action, step=self.env.step_count + 1
        )
        self.actions.append(action)
        turn.actions.append(action)
        turn.events.extend(info["events"])
        changes: list[StatusChange] = info["memory_changes"]
        for c in changes:
            if c.new == "verified":
                self.discovered.append(c.rule)
                turn.report += f"verified {c.rule}. "
            elif c.new in ("refuted", "retracted"):
                turn.report += f"{c.new} {c.rule}. "
                if c.new == "retracted":
                    self.retracted.append(c.rule)
        self.completed = bool(terminated)
        self.truncated = bool(truncated)


#: How the explorer chooses its next test (the ``strategy`` option).
STRATEGIES: dict[str, Callable[[_Run, Model, Belief], Found | None]] = {
    "survey": _Run._survey,
    "seek": _Run._seek,
    "direct": _Run._direct,
}
