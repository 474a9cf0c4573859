"""One real single-shot episode on the embedded Gemma 3 270M (real inference, tiny token budget)."""

from __future__ import annotations

import pytest
from escagent.env import make

from escagent.agents import make_agent
from escagent.agents.single_shot import SingleShotAgent
from escagent.backends.llamacpp import LlamaCppBackend
from escagent.thesis import bounded_action_plan, build_messages, udlr_to_lrf


def test_default_backend_is_the_embedded_model() -> None:
    agent = SingleShotAgent()
    assert isinstance(agent.backend, LlamaCppBackend)  # built lazily; the model loads on a call
    assert agent.backend.bound_schemas
    assert agent.response_model(1000).model_json_schema()["properties"]["actionSeq"]["maxItems"]


@pytest.mark.slow
def test_real_embedded_episode_parses_against_the_schema() -> None:
    agent = make_agent(
        "single-shot",
        encoding="text",
        backend="llamacpp",
        backend_options={"n_threads": 1},
        plan_chars=24,
        max_actions=6,
        timeout_s=240.0,
    )
    record = agent.run("lvl_1", seed=0)
    (turn,) = record.turns
    call = turn.call
    assert call is not None and call.backend == "llamacpp"
    assert call.error_kind is None, f"embedded reply failed: {call.error_kind}: {call.error}"
    assert call.raw.strip() and call.output_tokens > 0 and call.input_tokens > 100
    # the thesis prompt went out unchanged; the reply validates against the bounded schema
    env = make("lvl_1")
    env.reset(seed=0)
    assert call.messages == build_messages(env, "lvl_1", "none", "base", "text")
    reply = bounded_action_plan(24, 6).model_validate_json(call.raw).model_dump()
    assert call.parsed == reply and len(reply["plan"]) <= 24 and len(reply["actionSeq"]) <= 6
    assert record.plan == reply["plan"] and turn.requested == reply["actionSeq"]
    assert record.actions == udlr_to_lrf(reply["actionSeq"], 0)[: record.steps]
    assert record.config["schema"] == "bounded" and record.budgets["max_actions"] == 6
    assert record.input_tokens == call.input_tokens and record.seconds >= call.latency_s
