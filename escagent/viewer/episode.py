"""The episode page's content: turns as recorded, and every environment step rebuilt by replay.

Every :class:`~escagent.types.EpisodeRecord` lists the actions the environment executed, and the
environment is deterministic given the level and the reset seed, so the page replays them here and
sends the browser each state (the grid's letters as changes from the previous step, the agent's
pose, the typed events): its canvas draws the frame at any step, nothing depends on saved images.
A record whose replay disagrees with itself (a different step count or goal) is flagged.

The turns are read as JSON, so fields other issues add to them (for example a ``choices`` menu)
are shown as they are instead of being dropped. What the record's typed fields say (the world
model an episode ended with, why it stopped) is read from the typed
:class:`~escagent.types.EpisodeRecord` (:func:`typed`), never from the raw ``extra`` keys its JSON
keeps them under.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from escagent.types import EpisodeRecord

#: Turn fields shown in their own sections; anything else a turn carries is listed as is.
TURN_FIELDS = frozenset(
    {"index", "call", "reasoning", "requested", "actions", "events", "report", "invalid",
     "stopped_early"}
)  # fmt: skip
ACTION_NAMES = ("left", "right", "forward")


@dataclass
class Replay:
    """The episode's states as the browser draws them."""

    width: int = 0
    height: int = 0
    grid: list[str] = field(default_factory=list)  # the initial grid, one string per row
    changes: list[list[list[Any]]] = field(default_factory=list)  # per step: [x, y, letter]
    poses: list[list[int]] = field(default_factory=list)  # per state: x, y, dir, carrying
    events: list[list[dict[str, Any]]] = field(default_factory=list)  # per step
    turn_of_step: list[int] = field(default_factory=list)  # per step: index into turns
    completed: bool = False
    error: str | None = None


def replay(record: dict[str, Any]) -> Replay:
    """Replay the record's actions from its level and seed."""
    from escagent.env import make

    out = Replay()
    actions = [int(a) for a in record.get("actions") or []]
    try:
        env = make(
            str(record.get("level")),
            max_steps=len(actions) + 1,
            random_goal=bool((record.get("config") or {}).get("random_goal", True)),
        )
        env.reset(seed=record.get("seed"))
    except Exception as err:  # an unknown level name, a level file not at hand
        out.error = f"cannot replay level {record.get('level')!r}: {err}"
        return out
    out.width, out.height = env.width, env.height
    rows = env.grid_text().split("\n")
    out.grid = rows
    out.poses.append(_pose(env))
    for action in actions:
        if action not in (0, 1, 2):
            out.error = f"action {action!r} is not 0, 1 or 2; replay stopped"
            break
        _, _, terminated, _, info = env.step(action)
        new_rows = env.grid_text().split("\n")
        out.changes.append(
            [
                [x, y, new_rows[y][x]]
                for y in range(env.height)
                if new_rows[y] != rows[y]
                for x in range(env.width)
                if new_rows[y][x] != rows[y][x]
            ]
        )
        rows = new_rows
        out.poses.append(_pose(env))
        out.events.append([e.to_dict() for e in info["events"]])
        out.completed = out.completed or bool(terminated)
    out.turn_of_step = _turn_of_step(record, len(out.changes))
    if out.error is None and bool(record.get("completed")) != out.completed:
        out.error = (
            f"the replay {'reached' if out.completed else 'did not reach'} the goal but the record "
            f"says completed={record.get('completed')}: the level or seed differs from the run's"
        )
    return out


def _pose(env: Any) -> list[int]:
    x, y = env.agent_pos
    return [int(x), int(y), int(env.agent_dir), int(env.carrying is not None)]


def _turn_of_step(record: dict[str, Any], steps: int) -> list[int]:
    """Which turn executed each step (turns list their actions in order); -1 when no turn did."""
    out: list[int] = []
    for i, turn in enumerate(record.get("turns") or []):
        out += [i] * len(turn.get("actions") or [])
    return (out + [-1] * steps)[:steps]


@dataclass
class TurnView:
    """One turn, split into what the page shows."""

    index: int
    first_step: int
    last_step: int
    call: dict[str, Any] | None
    reasoning: str
    requested: list[Any]
    actions: list[int]
    events: list[dict[str, Any]]
    report: str
    invalid: list[str]
    stopped_early: str | None
    other: dict[str, Any]


def turns(record: dict[str, Any]) -> list[TurnView]:
    """The record's turns with the environment steps each covered (1-based, inclusive)."""
    out = []
    step = 0
    for i, turn in enumerate(record.get("turns") or []):
        acts = [int(a) for a in turn.get("actions") or []]
        out.append(
            TurnView(
                index=int(turn.get("index", i)),
                first_step=step + 1,
                last_step=step + len(acts),
                call=turn.get("call"),
                reasoning=str(turn.get("reasoning") or ""),
                requested=list(turn.get("requested") or []),
                actions=acts,
                events=list(turn.get("events") or []),
                report=str(turn.get("report") or ""),
                invalid=[str(x) for x in turn.get("invalid") or []],
                stopped_early=turn.get("stopped_early"),
                other={k: v for k, v in turn.items() if k not in TURN_FIELDS},
            )
        )
        step += len(acts)
    return out


def typed(record: dict[str, Any]) -> EpisodeRecord | None:
    """The record as :class:`~escagent.types.EpisodeRecord` (which reads its typed fields from
    wherever its JSON keeps them, old layouts included), or None when the JSON is no valid record
    (the page then shows what it holds, without the typed facts)."""
    from pydantic import ValidationError

    from escagent.types import EpisodeRecord

    try:
        return EpisodeRecord.model_validate(record)
    except ValidationError:
        return None


def run_id(record: EpisodeRecord | None) -> str | None:
    """The memory provenance id of the run that produced the record, if it kept one (the
    explorer's config, the discovery agent's own ``extra``)."""
    if record is None:
        return None
    value = record.config.get("run_id") or record.extra.get("run_id")
    return str(value) if value else None


def given_rules(record: EpisodeRecord | None) -> tuple[list[str], str]:
    """Rules an agent without a memory timeline acted on, and where they come from: the gold rules
    for ``nlwm=gold``, else the world model the record ends with."""
    from escagent.memory import gold_rules

    if record is None:
        return [], ""
    config = record.config
    if config.get("nlwm") == "gold" or config.get("world_model") == "gold":
        try:
            return [r.text for r in gold_rules(record.level)], "the level's gold rules"
        except Exception:
            return [], ""
    memory = record.memory_result
    if memory is not None and memory.world_model_rules:
        return list(memory.world_model_rules), "the world model at the end of the episode"
    return [], ""


def believed(rules: list[str]) -> dict[str, list[str]]:
    """What the skills planner believes about colours given ``rules`` (as the agents compute it)."""
    from escagent.agents.llm_common import believed_from_rules
    from escagent.memory import parse_rule

    parsed = []
    for text in rules:
        try:
            parsed.append(parse_rule(text))
        except ValueError:
            continue
    world = believed_from_rules(parsed)
    return {
        "passable": sorted(world.passable),
        "pickup": sorted(world.pickup),
        "opens": sorted(world.opens),
    }
