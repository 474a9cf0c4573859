"""The episode runner: the one place an episode is set up, timed and recorded.

Every agent used to create its environment, reset it, time itself, call the observer and fill the
common :class:`~escagent.types.EpisodeRecord` fields on its own. :func:`run_episode` now does that
for all of them, and an agent only decides: its ``play(episode)`` gets the reset environment (an
:class:`Episode`), acts in it, hands each finished turn to :meth:`Episode.add_turn` and returns what
only it knows (a :class:`Played`). So every record is built here, with the same meaning of
``steps``, ``llm_calls``, tokens, ``seconds`` and the replay settings (``random_goal``) for every
agent.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from escagent.env import EscGridEnv, make
from escagent.levels import Level
from escagent.types import EpisodeRecord, MemoryResult, OracleFacts, TurnObserver, TurnRecord


@dataclass
class Episode:
    """One running episode as an agent sees it: the environment already reset with ``seed``, the
    observation ``reset`` returned, and where finished turns go (the record and the observer)."""

    env: EscGridEnv
    obs: Any
    seed: int | None
    observer: TurnObserver | None = None
    turns: list[TurnRecord] = field(default_factory=list)

    def add_turn(self, turn: TurnRecord) -> None:
        """Record a finished turn and show it to the observer (live display, progress)."""
        self.turns.append(turn)
        if self.observer is not None:
            self.observer(turn)

    @property
    def llm_calls(self) -> int:
        """Model calls so far (one per turn that made one)."""
        return sum(1 for turn in self.turns if turn.call is not None)

    @property
    def input_tokens(self) -> int:
        return sum(turn.call.input_tokens for turn in self.turns if turn.call is not None)

    @property
    def output_tokens(self) -> int:
        return sum(turn.call.output_tokens for turn in self.turns if turn.call is not None)


@dataclass
class Played:
    """What an agent's ``play`` returns: the parts of the record only the agent knows.

    ``budgets`` defaults to the environment's step limit; ``actions`` are what the environment
    executed (0/1/2), in order. The typed results (``stop_reason`` to ``oracle``) become the
    record's fields of the same names; ``extra`` holds anything else the agent adds.
    """

    completed: bool
    actions: list[int]
    plan: str = ""
    budgets: dict[str, Any] | None = None
    config: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    stop_reason: str | None = None
    discoveries: list[str] | None = None
    retracted: list[str] | None = None
    tests: list[str] | None = None
    memory_result: MemoryResult | None = None
    oracle: OracleFacts | None = None


class Player(Protocol):
    """What :func:`run_episode` needs of an agent. ``max_steps`` (None: the level's) and
    ``random_goal`` (draw the goal of ``*_rand`` levels at reset) configure the environment."""

    name: str
    max_steps: int | None

    def play(self, episode: Episode) -> Played: ...


def run_episode(
    agent: Player,
    level: str | Path | Level,
    seed: int | None = None,
    observer: TurnObserver | None = None,
) -> EpisodeRecord:
    """Play one episode of ``level`` with ``agent`` and return its record.

    Builds the environment (the agent's ``max_steps`` and ``random_goal``), resets it with ``seed``,
    lets the agent play, and fills the common fields: steps the environment counted, model calls
    and tokens summed over the turns, wall-clock seconds of the whole episode. An agent that has a
    ``random_goal`` option gets it into ``config``, so a replay (``cli/run.py``, ``media.py``)
    rebuilds the goal the episode had.
    """
    prepare = getattr(agent, "prepare", None)
    if callable(prepare):  # e.g. load a policy before the episode's clock starts
        prepare()
    started = time.perf_counter()
    random_goal = getattr(agent, "random_goal", None)
    env = make(
        level,
        max_steps=agent.max_steps,
        random_goal=True if random_goal is None else bool(random_goal),
    )
    obs, _ = env.reset(seed=seed)
    episode = Episode(env, obs, seed, observer)
    played = agent.play(episode)
    config = dict(played.config)
    if random_goal is not None:
        config.setdefault("random_goal", bool(random_goal))
    record = EpisodeRecord(
        level=env.level.name,
        agent=agent.name,
        seed=seed,
        completed=played.completed,
        steps=env.step_count,
        actions=played.actions,
        plan=played.plan,
        llm_calls=episode.llm_calls,
        input_tokens=episode.input_tokens,
        output_tokens=episode.output_tokens,
        seconds=time.perf_counter() - started,
        turns=episode.turns,
        budgets={"max_steps": env.max_steps} if played.budgets is None else played.budgets,
        config=config,
        error=played.error,
        extra=played.extra,
        stop_reason=played.stop_reason,
        discoveries=played.discoveries,
        retracted=played.retracted,
        tests=played.tests,
        memory_result=played.memory_result,
        oracle=played.oracle,
    )
    return note_failed_calls(record)


#: Error kinds of a whole episode (``record.extra["error_kind"]``; the call-level kinds are
#: :data:`escagent.backends.ERROR_KINDS`).
EPISODE_ERROR_KINDS: dict[str, str] = {
    "all_calls_failed": "every model call of the episode failed (no usable reply): its outcome "
    "says nothing about what the model would decide",
}


def note_failed_calls(record: EpisodeRecord) -> EpisodeRecord:
    """Mark an episode whose every model call failed (HTTP errors, timeouts, garbage): set
    ``error`` (what failed, how often, the last reason) and ``extra["error_kind"]``, so that such
    an episode is never mistaken for the model's own result (the single-shot agent's empty plan
    after a bad reply, as in the thesis, is still played and scored)."""
    calls = [turn.call for turn in record.turns if turn.call is not None]
    if not calls or any(call.error_kind is None for call in calls):
        return record
    counts = Counter(str(call.error_kind) for call in calls)
    shown = ", ".join(f"{n} x {kind}" for kind, n in counts.most_common())
    last = calls[-1].error or calls[-1].error_kind
    message = f"every model call failed ({shown}); the last: {last}"
    record.error = f"{record.error}; {message}" if record.error else message
    record.extra["error_kind"] = "all_calls_failed"
    record.extra["call_errors"] = dict(counts)
    return record
