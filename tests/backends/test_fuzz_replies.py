"""Fuzz: thousands of random and hostile replies through ``complete`` with a schema.

No exception may escape, every failure must carry a known kind and a reason, every success must be
a valid instance whose record matches it, and every record must survive JSON serialisation (it goes
into SQLite and JSON logs). Derandomised, so the suite stays deterministic.
"""

from __future__ import annotations

import json
from typing import Any, Literal

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, Field, field_validator

from escagent.backends import ERROR_KINDS, CallOptions, GenerationError, ScriptedBackend
from escagent.backends.schema import parse_reply


class Note(BaseModel):
    kind: Literal["wall", "door", "key"]
    x: int = Field(ge=0, le=21)


class Plan(BaseModel):
    plan: str = Field(max_length=300)
    actionSeq: list[int] = Field(max_length=50)
    notes: list[Note] = Field(default_factory=list, max_length=5)

    @field_validator("actionSeq")
    @classmethod
    def _vocabulary(cls, value: list[int]) -> list[int]:
        if any(v not in (0, 1, 2, 3) for v in value):
            raise ValueError("action codes must be 0..3")
        return value


json_scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30)
# Two levels of nesting, spelled out: st.recursive is several times slower to draw from.
json_values = (
    json_scalars
    | st.lists(json_scalars, max_size=4)
    | st.dictionaries(st.text(max_size=8), json_scalars, max_size=3)
    | st.lists(st.lists(json_scalars, max_size=3), max_size=3)
)
good_dicts = st.fixed_dictionaries(
    {
        "plan": st.text(max_size=40),
        "actionSeq": st.lists(st.integers(-2, 5), max_size=60),
    },
    optional={
        "notes": st.lists(
            st.fixed_dictionaries(
                {"kind": st.sampled_from(["wall", "door", "key", "goal"]), "x": st.integers(-3, 25)}
            ),
            max_size=6,
        )
    },
)
mutated = st.dictionaries(
    st.sampled_from(["plan", "actionSeq", "notes", "extra"]), json_values, max_size=4
)


@st.composite
def damaged(draw: st.DrawFn) -> str:
    """Valid-looking JSON, then cut, wrapped, padded or corrupted."""
    text = json.dumps(draw(good_dicts | mutated), allow_nan=True)
    how = draw(st.sampled_from(["cut", "fence", "prose", "bom", "nul", "dup", "as-is"]))
    if how == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if how == "fence":
        return f"```json\n{text}\n```"
    if how == "prose":
        return f"{draw(st.text(max_size=20))} {text} {draw(st.text(max_size=20))}"
    if how == "bom":
        return "\ufeff" + text
    if how == "nul":
        i = draw(st.integers(0, len(text)))
        return text[:i] + "\x00" + text[i:]
    if how == "dup":
        return text + text
    return text


hostile = st.sampled_from(
    [
        "",
        " \n\t",
        "[" * 50_000,
        "{" * 50_000,
        '{"plan": "' + "x" * 200_000 + '", "actionSeq": []}',
        '{"plan": "p", "actionSeq": [' + "1" * 6000 + "]}",
        '{"plan": "p", "actionSeq": [NaN, Infinity, -Infinity]}',
        '{"plan": "\\ud800", "actionSeq": []}',
        '{"plan": "p", "actionSeq": [0], "plan": 3}',
        '{"plan": null, "actionSeq": null}',
        '{"plan": "p", "actionSeq": [' + ",".join(["0"] * 5000) + "]}",
        '{"plan": "p", "actionSeq": [1e400]}',
        '{"plan": "p", "actionSeq": [true, false]}',
        '{"plan": "p", "actionSeq": [1.0, 2.5]}',
        '{"plan": "p", "actionSeq": "0123"}',
        "null",
        "42",
        '"just a string"',
        "```\n```",
        "\ud800\udfff\udc00",
    ]
)
failures = st.sampled_from(
    [
        TimeoutError("slow"),
        TimeoutError(),
        GenerationError("backend_error", "HTTP 502"),
        RuntimeError("decode failed"),
        ValueError(""),
        KeyError("choices"),
        MemoryError(),
    ]
)
items = (
    st.text()
    | damaged()
    | hostile
    | good_dicts
    | mutated
    | st.lists(json_values, max_size=3)
    | json_values.map(lambda v: json.dumps(v))
    | failures
)


def _check(reply: Any, retries: int) -> None:
    record = reply.record
    assert 0 <= record.retries <= retries
    if reply.value is None:
        assert record.error_kind in ERROR_KINDS, record.error_kind
        assert isinstance(record.error, str) and record.error.strip()
        assert len(record.error) <= 500
        assert record.parsed is None
    else:
        assert isinstance(reply.value, Plan) and record.error is None and record.error_kind is None
        assert record.parsed == reply.value.model_dump(mode="json")
        assert all(a in (0, 1, 2, 3) for a in reply.value.actionSeq)
    json.dumps(record.model_dump(), ensure_ascii=True)


@settings(
    max_examples=1000,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(script=st.lists(items, min_size=1, max_size=3), retries=st.integers(0, 2))
def test_no_reply_crashes_complete(script: list[Any], retries: int) -> None:
    backend = ScriptedBackend(script, when_exhausted="repeat")
    reply = backend.complete(
        [{"role": "user", "content": "go"}], Plan, CallOptions(retries=retries)
    )
    _check(reply, retries)
    assert backend.call_count == reply.record.retries + 1


@settings(max_examples=1000, deadline=None, derandomize=True, database=None)
@given(text=st.text() | damaged() | hostile, strict=st.booleans(), truncated=st.booleans())
def test_parser_never_raises(text: str, strict: bool, truncated: bool) -> None:
    result = parse_reply(text, Plan, strict=strict, truncated=truncated)
    if result.ok:
        assert isinstance(result.value, Plan)
    else:
        assert result.error_kind in ERROR_KINDS and result.error
