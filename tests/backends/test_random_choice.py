"""The random-choice planner: every reply validates against the schema and is reproducible."""

from __future__ import annotations

from escagent.agents import make_agent
from escagent.backends import CallOptions, make_backend
from escagent.planner import reply_model
from escagent.planning.actions import Skill


def test_replies_are_schema_valid_and_reproducible() -> None:
    schema = reply_model(Skill, 6)
    texts = []
    for seed in range(200):
        backend = make_backend("random")
        reply = backend.complete(
            [{"role": "user", "content": "go"}], schema, CallOptions(seed=seed, retries=0)
        )
        assert reply.ok and reply.value is not None, reply.record.error
        assert 1 <= len(reply.value.actions) <= 6  # type: ignore[attr-defined]
        texts.append(reply.text)
    again = make_backend("random").complete(
        [{"role": "user", "content": "go"}], schema, CallOptions(seed=0, retries=0)
    )
    assert again.text == texts[0] and len(set(texts)) > 150


def test_random_planner_runs_the_closed_loop_at_equal_budget() -> None:
    record = make_agent("feedback", backend="random", llm_calls=5, actions="udlr").run(
        "lvl_1", seed=3
    )
    assert record.llm_calls == 5 and record.config["backend"] == "random"
    assert all(t.call is not None and t.call.error is None for t in record.turns)
    assert set(record.actions) <= {0, 1, 2}
