"""The planner prompt holds every part the loop gives it; the reply schema is bounded."""

from __future__ import annotations

from escagent.backends import CallOptions, ScriptedBackend, bounded_json_schema
from escagent.planner import Planner, PromptParts, reply_model
from escagent.planning.actions import get_interface


def planner(backend: ScriptedBackend, chunk: int = 5) -> Planner:
    skills = get_interface("skills")
    return Planner(
        backend,
        interface_description=skills.description,
        item_type=skills.item_type,
        chunk=chunk,
        width=22,
        height=22,
        extra_instructions=" Explore first.",
        options=CallOptions(retries=0),
    )


PARTS = PromptParts("WM-TEXT", "STATE-TEXT", "HISTORY-TEXT", "BUDGET-TEXT", "[Extra]\nX\n")


def test_messages_hold_every_part_in_order() -> None:
    system, user = planner(ScriptedBackend([])).messages(PARTS)
    assert system.role == "system" and user.role == "user"
    assert "22 x 22 cells" in system.content and '"skill": "go_to"' in system.content
    assert "at most 5 items" in system.content and system.content.rstrip().endswith(
        "Explore first."
    )
    order = [
        "[World model]\nWM-TEXT",
        "[State]\nSTATE-TEXT",
        "HISTORY-TEXT",
        "[Extra]\nX",
        "[Budget]\nBUDGET-TEXT",
    ]
    positions = [user.content.index(part) for part in order]
    assert positions == sorted(positions)


def test_reply_schema_is_bounded_for_grammar_decoding() -> None:
    schema = bounded_json_schema(reply_model(int, 7))
    props = schema["properties"]
    assert props["actions"]["maxItems"] == 7 and props["actions"]["minItems"] == 1
    assert props["reasoning"]["maxLength"] == 240
    assert props["hypotheses"]["maxItems"] == 2


def test_decide_parses_a_reply_and_survives_a_bad_one() -> None:
    good = {
        "reasoning": "go",
        "hypotheses": [{"rule": "passable(brown)", "test": "walk"}],
        "actions": [{"skill": "step", "direction": "up", "n": 2}],
    }
    backend = ScriptedBackend([good, "{broken"])
    p = planner(backend)
    decision = p.decide(PARTS)
    assert decision.reasoning == "go" and decision.hypotheses[0].rule == "passable(brown)"
    assert decision.actions[0].skill == "step" and decision.call.error is None
    bad = p.decide(PARTS)
    assert bad.actions == [] and bad.call.error_kind in {"invalid_json", "truncated"}
