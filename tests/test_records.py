"""Typed records: events as a discriminated union on ``kind`` and the record's typed fields,
with the JSON layout of the records written before them (flat keys inside ``extra``)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from pydantic import ValidationError

from escagent.agents import make_agent
from escagent.types import (
    EVENT_TYPES,
    Blocked,
    DoorsOpened,
    EpisodeRecord,
    MemoryResult,
    Moved,
    OracleFacts,
    TurnRecord,
    event_from_dict,
)

MEMORY = {
    "world_model_precision": 1.0,
    "world_model_recall": 0.5,
    "gold_missing": ["goal(green)"],
    "gold_verified_at": [{"rule": "passable(brown)", "step": 4}],
    "world_model": "Brown cells can be walked through.",
    "world_model_rules": ["passable(brown)"],
    "memory": "m",
    "memory_db": "/tmp/m.db",
}


def old_record(**extra: Any) -> dict[str, Any]:
    """A record as JSON held it before the typed fields (everything inside ``extra``)."""
    return {
        "level": "lvl_1",
        "agent": "discovery",
        "seed": 0,
        "completed": False,
        "steps": 3,
        "actions": [2, 2, 2],
        "extra": extra,
    }


def test_events_are_a_union_discriminated_on_kind() -> None:
    moved = Moved((1, 2), (2, 2), None, None)
    turn = TurnRecord(index=0, events=[moved, {"kind": "doors_opened", "positions": [[3, 4]]}])
    assert turn.events[0] is moved  # the environment's object, not a copy
    assert turn.events[1] == DoorsOpened(((3, 4),))
    dumped = json.loads(turn.model_dump_json())["events"]
    assert dumped == [moved.to_dict(), {"kind": "doors_opened", "positions": [[3, 4]]}]
    assert next(iter(dumped[0])) == "kind"  # the tag leads, as Event.to_dict writes it
    assert TurnRecord.model_validate_json(turn.model_dump_json()).events == turn.events


@pytest.mark.parametrize(
    "bad",
    [
        {"kind": "teleported", "at": [1, 1]},
        {"at": [1, 1]},
        {"kind": "moved", "from_pos": [1, 2]},  # fields missing
        {"kind": "blocked", "agent_pos": [0, 0], "at": "here", "colour": None, "object": "wall"},
    ],
)
def test_a_bad_event_is_refused_with_its_place(bad: dict[str, Any]) -> None:
    with pytest.raises(ValidationError, match=r"events\.0"):
        TurnRecord(index=0, events=[bad])


def test_event_from_dict_inverts_to_dict_for_every_kind() -> None:
    blocked = Blocked((0, 0), (1, 0), "grey", "wall", beyond_colour=None)
    assert event_from_dict(blocked.to_dict()) == blocked
    assert set(EVENT_TYPES) >= {"moved", "blocked", "goal_reached"}
    with pytest.raises(ValueError, match="not an event"):
        event_from_dict({"kind": "teleported"})


def test_old_records_load_into_typed_fields_and_dump_byte_identical() -> None:
    extra = {
        "stop_reason": "budget exhausted: llm_calls",
        "discoveries": ["passable(brown)"],
        "retracted": [],
        **MEMORY,
        "run_id": "abc",
        "world_model_prediction": {"interaction_accuracy": 0.5},
    }
    text = json.dumps(old_record(**extra))
    record = EpisodeRecord.model_validate_json(text)
    assert record.stop_reason == "budget exhausted: llm_calls"
    assert record.discoveries == ["passable(brown)"] and record.retracted == []
    assert record.memory_result == MemoryResult(**MEMORY)
    assert list(record.extra) == ["run_id", "world_model_prediction"]
    again = json.loads(record.model_dump_json())
    assert list(again["extra"].items()) == list(extra.items())  # keys and their order
    assert "stop_reason" not in again and "memory_result" not in again  # no new top-level keys
    assert EpisodeRecord.model_validate_json(record.model_dump_json()) == record


def test_oracle_facts_round_trip_through_extra() -> None:
    facts = OracleFacts(
        optimal=True, lower_bound=14, search_seconds=0.5, configurations=9, reason="proved"
    )
    record = EpisodeRecord.model_validate(old_record(**facts.to_extra(), planned=3))
    assert record.oracle == facts and record.extra == {"planned": 3}
    assert json.loads(record.model_dump_json())["extra"] == {**facts.to_extra(), "planned": 3}


def test_typed_fields_set_directly_and_absent_ones_stay_out_of_the_json() -> None:
    record = EpisodeRecord(
        level="lvl_1", agent="feedback", completed=True, steps=1, actions=[2], stop_reason="goal"
    )
    assert json.loads(record.model_dump_json())["extra"] == {"stop_reason": "goal"}
    plain = EpisodeRecord(level="lvl_1", agent="random", completed=False, steps=0, actions=[])
    assert json.loads(plain.model_dump_json())["extra"] == {}
    assert plain.discoveries is None and plain.memory_result is None and plain.oracle is None
    # a dump without ``extra`` keeps the typed fields under their own names
    assert record.model_dump(include={"level", "stop_reason"}) == {
        "level": "lvl_1",
        "stop_reason": "goal",
    }


def test_a_typed_key_written_into_extra_is_an_error_that_says_what_to_do() -> None:
    record = EpisodeRecord(level="lvl_1", agent="feedback", completed=True, steps=1, actions=[2])
    record.extra["stop_reason"] = "goal"
    with pytest.raises(ValueError, match=r"record\.stop_reason"):
        record.model_dump_json()


def test_every_agent_sets_its_typed_fields(tmp_path: Any) -> None:
    oracle = make_agent("oracle").run("lvl_1", seed=0)
    assert oracle.oracle is not None and oracle.oracle.optimal
    assert oracle.stop_reason is None and oracle.discoveries is None
    explorer = make_agent("explorer", memory_db=str(tmp_path / "m.db")).run("lvl_1", seed=0)
    assert explorer.memory_result is not None and explorer.discoveries
    assert explorer.tests is not None and explorer.retracted == []
    assert not {"discoveries", "tests", "world_model_recall"} & explorer.extra.keys()
