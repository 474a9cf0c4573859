"""``--backend openai`` against a stand-in OpenAI-compatible server on 127.0.0.1 (the ``openai``
extra), and the clear errors when an optional extra is missing."""

from __future__ import annotations

import importlib.util
import json
import sys
from collections.abc import Iterator

import pytest
from pydantic import BaseModel, Field
from typer.testing import CliRunner

from escagent.backends import BackendUnavailable, CallOptions, check_backend, make_backend
from escagent.cli import app

from .openai_standin import OpenAIStandIn, Reply, openai_standin

pytest.importorskip("langchain_openai", reason="the optional extra 'openai' is not installed")


class Move(BaseModel):
    plan: str = Field(max_length=200)
    actionSeq: list[int] = Field(max_length=20)


MESSAGES = [{"role": "system", "content": "sys"}, {"role": "user", "content": "go"}]
RIGHT_14 = json.dumps({"plan": "go right", "actionSeq": [0] * 14})


@pytest.fixture
def server() -> Iterator[OpenAIStandIn]:
    with openai_standin(["qwen2.5-7b"]) as state:
        yield state


def test_structured_call_sends_schema_and_sampling(server: OpenAIStandIn) -> None:
    server.default = Reply(content='{"plan": "p", "actionSeq": [1, 2]}')
    backend = make_backend("openai", model="qwen2.5-7b", base_url=server.base_url)
    reply = backend.complete(MESSAGES, Move, CallOptions(temperature=0.2, seed=9, max_tokens=64))
    assert reply.ok and reply.value == Move(plan="p", actionSeq=[1, 2])
    sent = server.requests[0]
    assert sent["model"] == "qwen2.5-7b"
    assert (sent["temperature"], sent["seed"]) == (0.2, 9)
    assert 64 in (sent.get("max_tokens"), sent.get("max_completion_tokens"))
    assert sent["response_format"]["type"] == "json_schema"
    assert (
        sent["response_format"]["json_schema"]["schema"]["properties"]["plan"]["maxLength"] == 200
    )
    assert [m["role"] for m in sent["messages"]] == ["system", "user"]
    record = reply.record
    assert (record.backend, record.model, record.server) == (
        "openai",
        "qwen2.5-7b",
        server.base_url,
    )
    assert record.sampling == {"temperature": 0.2, "seed": 9, "max_tokens": 64}
    assert (record.input_tokens, record.output_tokens) == (11, 7)


def test_a_reply_cut_at_the_token_limit_is_truncated(server: OpenAIStandIn) -> None:
    server.default = Reply(content='{"plan": "going", "actionSeq": [0, 0', finish_reason="length")
    backend = make_backend("openai", model="qwen2.5-7b", base_url=server.base_url)
    reply = backend.complete(MESSAGES, Move, CallOptions(retries=0))
    assert reply.value is None and reply.record.error_kind == "truncated"


def test_base_url_from_the_environment(
    server: OpenAIStandIn, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OPENAI_BASE_URL", server.base_url + "/")
    server.default = Reply(content="hello")
    backend = make_backend("openai", model="qwen2.5-7b")
    assert backend.complete(MESSAGES).text == "hello" and backend.server == server.base_url


def test_availability_checks_server_and_model(server: OpenAIStandIn) -> None:
    usable, reason = check_backend("openai", model="qwen2.5-7b", base_url=server.base_url)
    assert usable, reason
    usable, reason = check_backend("openai", model="llama-70b", base_url=server.base_url)
    assert not usable and "does not serve 'llama-70b'" in reason
    usable, reason = check_backend("openai", base_url="http://127.0.0.1:9/v1")
    assert not usable and "no OpenAI-compatible server" in reason


def test_cli_runs_single_shot_end_to_end(server: OpenAIStandIn) -> None:
    server.default = Reply(content=RIGHT_14)
    result = CliRunner().invoke(
        app,
        [
            "run", "--agent", "single-shot", "--level", "lvl_1", "--backend", "openai",
            "--model", "qwen2.5-7b", "--backend-opt", f"base_url={server.base_url}",
            "--format", "json", "--no-png",
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout.strip().splitlines()[-1])
    assert data["completed"] and data["steps"] == 14
    assert server.requests[0]["seed"] == 0 and server.requests[0]["temperature"] == 0.0


def test_missing_openai_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "langchain_openai" else real(name, *a),
    )
    with pytest.raises(BackendUnavailable, match=r"optional extra 'openai'.*\.\[openai\]"):
        make_backend("openai", model="m")


def test_missing_embedded_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without llama-cpp-python the embedded backend says which extra to install."""
    monkeypatch.setitem(sys.modules, "llama_cpp", None)
    usable, reason = check_backend("llamacpp")
    assert not usable and "optional extra 'embedded'" in reason and ".[embedded]" in reason
    result = CliRunner().invoke(
        app, ["run", "--agent", "single-shot", "--level", "lvl_1", "--no-png"]
    )
    assert result.exit_code == 1
    assert "optional extra 'embedded'" in result.output
