"""Event-based interaction on crafted episodes in the real environment, and efficiency."""

from __future__ import annotations

import pytest
from escagent.env import make
from escagent.levels import Discovery, load_level

from escagent.metrics.events import (
    as_events,
    episode_metrics,
    interacted,
    interaction,
    replay_events,
    step_ratio,
    triggered,
)
from escagent.types import EpisodeRecord, TurnRecord

LEFT, RIGHT, FWD = 0, 1, 2
NONE_TRIGGERED = dict.fromkeys((d.value for d in Discovery), False)


def _only(*names: str) -> dict[str, bool]:
    return {**NONE_TRIGGERED, **dict.fromkeys(names, True)}


def test_false_wall_when_the_agent_walks_onto_brown() -> None:
    # lvl_1's ring has a gap at (18, 8): walking straight to the goal crosses no brown cell.
    assert triggered(replay_events("lvl_1", [FWD] * 14)) == NONE_TRIGGERED
    assert triggered(replay_events("lvl_1", [LEFT, FWD, FWD])) == NONE_TRIGGERED  # at (5, 6)
    events = replay_events("lvl_1", [LEFT, FWD, FWD, FWD])  # onto the brown cell (5, 5)
    assert triggered(events) == _only("false_wall")
    assert interaction(events, load_level("lvl_1").discoveries) == {"false_wall": True}


def test_crate_button_when_the_pushed_crate_opens_the_doors(tiny) -> None:
    assert triggered(replay_events(tiny("..cp.d"), [FWD])) == _only("crate_button")
    # Two buttons: pressing one opens nothing.
    assert triggered(replay_events(tiny("..cp.p.d"), [FWD])) == NONE_TRIGGERED


def test_crate_button_on_lvl_3() -> None:
    # lvl_3: agent (5, 8) facing right, crate (9, 8), button (12, 8), door (18, 9).
    level = load_level("lvl_3")
    assert level.cells("c") == [(9, 8)] and level.cells("p") == [(12, 8)]
    events = replay_events(level, [FWD] * 6)
    assert triggered(events)["crate_button"]
    assert interacted(events, level.discoveries)
    assert not interacted(replay_events(level, [FWD] * 5), level.discoveries)


def test_key_keydoor_needs_the_agent_to_open_the_door_with_a_picked_key(tiny) -> None:
    events = replay_events("lvl_5", [FWD] * 13)
    assert triggered(events) == _only("key_keydoor")
    assert not triggered(replay_events("lvl_5", [FWD] * 12))["key_keydoor"]  # key, no door yet
    # A key crate opening the door is not the Key-KeyDoor discovery (it is a key-crate one).
    by_crate = triggered(replay_events(tiny("..ck.t."), [FWD] * 4))
    assert by_crate == _only("keycrate_creation")


def test_keycrate_creation_absorbed_or_carried(tiny) -> None:
    assert triggered(replay_events(tiny("..ck.."), [FWD])) == _only("keycrate_creation")
    # Pick the key up, walk round, push a crate into another crate while carrying it.
    carried = replay_events(tiny("..k.cc."), [FWD, FWD, FWD])
    assert triggered(carried)["keycrate_creation"]


def test_keycrate_duplication(tiny) -> None:
    assert triggered(replay_events(tiny("..Kc.."), [FWD])) == _only("keycrate_duplication")
    level = load_level("lvl_12")
    assert set(level.discoveries) == {Discovery.KEYCRATE_CREATION, Discovery.KEYCRATE_DUPLICATION}


def test_either_intended_discovery_counts_for_interacted() -> None:
    level = load_level("lvl_9")
    assert set(level.discoveries) == {Discovery.CRATE_BUTTON, Discovery.KEY_KEYDOOR}
    wall_only = replay_events("lvl_1", [LEFT, FWD, FWD, FWD])
    assert not interacted(wall_only, level.discoveries)  # false wall is not intended on lvl_9
    assert interacted(replay_events("lvl_5", [FWD] * 13), level.discoveries)


def test_events_as_dicts_and_bad_events() -> None:
    events = replay_events("lvl_5", [FWD] * 13)
    assert triggered([e.to_dict() for e in events]) == triggered(events)
    with pytest.raises(ValueError, match="not an escagent event"):
        as_events([{"kind": "teleported"}])


def test_episode_metrics_from_turn_events_or_by_replay() -> None:
    env = make("lvl_5")
    env.reset(seed=3)
    events: list[dict] = []
    for _ in range(14):
        events.extend(e.to_dict() for e in env.step(FWD)[4]["events"])
    turn = TurnRecord(index=0, actions=[FWD] * 14, events=events)
    with_events = EpisodeRecord(
        level="lvl_5",
        agent="scripted",
        seed=3,
        completed=True,
        steps=14,
        actions=[FWD] * 14,
        llm_calls=1,
        input_tokens=100,
        output_tokens=20,
        seconds=0.5,
        turns=[turn],
    )
    m = episode_metrics(with_events, optimal_steps=14)
    assert m.interaction == {"key_keydoor": True} and m.interacted
    assert m.step_ratio == 1.0 and m.llm_calls == 1 and m.input_tokens == 100
    replayed = episode_metrics(with_events.model_copy(update={"turns": []}), optimal_steps=7)
    assert replayed.interaction == {"key_keydoor": True} and replayed.step_ratio == 2.0
    failed = episode_metrics(
        with_events.model_copy(update={"completed": False, "turns": []}), optimal_steps=7
    )
    assert failed.step_ratio is None


def test_step_ratio() -> None:
    assert step_ratio(21, 14) == 1.5
    with pytest.raises(ValueError, match="optimal_steps must be positive"):
        step_ratio(3, 0)
