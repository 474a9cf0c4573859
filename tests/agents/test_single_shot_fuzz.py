"""Random and hostile replies through the single-shot agent: nothing escapes, every failure has a
recorded reason, and whatever runs is exactly the thesis' conversion of the valid codes."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from escagent.agents.single_shot import SchemaChoice, SingleShotAgent
from escagent.backends import GenerationError, ScriptedBackend
from escagent.thesis import udlr_to_lrf
from escagent.thesis.actions import is_udlr

BUDGET = 40

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=30)
)
json_values = st.recursive(
    json_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
codes = st.integers(min_value=-3, max_value=8) | st.integers() | json_scalars
plausible = st.fixed_dictionaries(
    {"plan": st.text(max_size=200) | json_values, "actionSeq": st.lists(codes, max_size=120)}
) | st.fixed_dictionaries({"plan": st.text(max_size=50)}, optional={"actionSeq": json_values})


def _dump(value: Any) -> str:
    return json.dumps(value, allow_nan=True)


hostile_text = st.one_of(
    st.text(max_size=300),
    plausible.map(_dump),
    plausible.map(lambda v: f"Sure! Here is the plan:\n```json\n{_dump(v)}\n```"),
    plausible.map(lambda v: _dump(v)[: len(_dump(v)) // 2]),  # cut off mid-reply
    json_values.map(_dump),
    st.just('{"plan": "' + "[" * 5000 + '"}'),
    st.just("[" * 100_000),  # nesting that breaks naive decoders
    st.just('{"plan": "x", "actionSeq": [' + ",".join(["1"] * 5000) + "]}"),
    st.just('{"plan": "\\ud800\\udfff\\u0000", "actionSeq": [1e400, -0, 3]}'),
)
well_formed = st.fixed_dictionaries(
    {
        "plan": st.text(max_size=120),
        "actionSeq": st.lists(st.integers(0, 3), max_size=40)
        | st.lists(st.integers(0, 3), min_size=41, max_size=200)  # more than the budget
        | st.builds(
            lambda n, tail: [0] * n + tail, st.integers(12, 16), st.lists(st.integers(0, 3))
        )
        | st.lists(st.integers(-2, 6), max_size=20),
    }
)
failures = st.sampled_from(
    [TimeoutError("no answer"), GenerationError("backend_error", "HTTP 502"), OSError("reset")]
)
replies = st.one_of(
    well_formed, well_formed, well_formed.map(_dump), hostile_text, plausible, failures
)


def _check(record: Any, schema: str) -> None:
    assert record.llm_calls == 1 and len(record.turns) == 1
    turn = record.turns[0]
    call = turn.call
    assert call is not None
    json.loads(record.model_dump_json())  # always writable as JSON
    assert set(record.actions) <= {0, 1, 2} and record.steps == len(record.actions) <= BUDGET
    if call.error_kind is not None:
        assert call.error, "a failure without its reason"
        assert record.plan == "" and record.actions == [] and turn.stopped_early == "invalid_reply"
        assert turn.invalid and call.error_kind in turn.invalid[0]
        return
    valid = [c for c in turn.requested if is_udlr(c)]
    if len(valid) != len(turn.requested):
        assert any("outside 0..3 skipped" in r for r in turn.invalid)
        assert schema == "thesis"
    expected = udlr_to_lrf(valid[:BUDGET], 0)[:BUDGET]
    assert record.actions == expected[: record.steps]
    if record.steps < len(expected):
        assert record.completed and turn.stopped_early == "goal"
    if len(udlr_to_lrf(valid, 0)) > BUDGET:
        assert any("step budget" in r for r in turn.invalid)


@settings(
    max_examples=1500,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(reply=replies, schema=st.sampled_from(["thesis", "bounded"]), retries=st.integers(0, 1))
def test_no_reply_breaks_the_agent(reply: Any, schema: SchemaChoice, retries: int) -> None:
    backend = ScriptedBackend([reply], when_exhausted="repeat")
    agent = SingleShotAgent(
        backend=backend, schema=schema, retries=retries, max_steps=BUDGET, plan_chars=80
    )
    record = agent.run("lvl_1", seed=1)
    _check(record, schema)
    call = record.turns[0].call
    assert call is not None and call.retries == backend.call_count - 1
    assert backend.call_count == (1 + retries if call.error_kind else 1)
