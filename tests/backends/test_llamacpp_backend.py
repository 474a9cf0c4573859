"""The embedded llama.cpp backend: helpers without a model, then one real Gemma 3 270M call."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import pytest
from pydantic import BaseModel, Field

from escagent.backends import BackendUnavailable, CallOptions, ChatMessage, llamacpp
from escagent.backends.llamacpp import LlamaCppBackend, default_threads, fold_system


def test_system_message_folded_into_first_user_turn() -> None:
    msgs = [
        ChatMessage(role="system", content="rules"),
        ChatMessage(role="user", content="q1"),
        ChatMessage(role="assistant", content="a1"),
        ChatMessage(role="user", content="q2"),
    ]
    assert fold_system(msgs) == [
        {"role": "user", "content": "rules\n\nq1"},
        {"role": "assistant", "content": "a1"},
        {"role": "user", "content": "q2"},
    ]
    assert fold_system([ChatMessage(role="system", content="only")]) == [
        {"role": "user", "content": "only"}
    ]


def test_threads_from_environment_or_free_cores(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(llamacpp.THREADS_ENV, "3")
    assert default_threads() == 3 and LlamaCppBackend().n_threads == 3
    assert LlamaCppBackend(n_threads=1).n_threads == 1
    monkeypatch.setenv(llamacpp.THREADS_ENV, "many")
    with pytest.raises(ValueError, match="positive integer"):
        default_threads()
    monkeypatch.delenv(llamacpp.THREADS_ENV)
    monkeypatch.setattr(llamacpp.os, "getloadavg", lambda: (1.2, 0.0, 0.0))
    monkeypatch.setattr(llamacpp.os, "sched_getaffinity", lambda _pid: {0, 1, 2, 3})
    assert default_threads() == 3
    monkeypatch.setattr(llamacpp.os, "getloadavg", lambda: (9.0, 0.0, 0.0))
    assert default_threads() == 1


def test_missing_model_file_is_unavailable(tmp_path: Path) -> None:
    backend = LlamaCppBackend(tmp_path / "nope.gguf", n_threads=1)
    assert backend.model == "nope.gguf"
    with pytest.raises(BackendUnavailable, match="GGUF model file not found"):
        backend.complete([ChatMessage(role="user", content="hi")])
    usable, reason = llamacpp.availability(model_path=str(tmp_path / "nope.gguf"))
    assert not usable and "not found" in reason


def test_packaged_model_is_available() -> None:
    usable, reason = llamacpp.availability()
    assert usable, reason
    path = llamacpp.default_model_path()
    assert path.is_file() and path.stat().st_size > 200_000_000


class Answer(BaseModel):
    direction: Literal["left", "right", "up", "down"]
    steps: list[int] = Field(max_length=3)
    why: str = Field(max_length=40)


@pytest.mark.slow
def test_real_gemma_structured_reply() -> None:
    """Real inference on the packaged base model: the grammar makes the reply parse."""
    backend = LlamaCppBackend(n_threads=1)
    messages = [
        ChatMessage(role="system", content="You steer a robot. Reply in JSON."),
        ChatMessage(role="user", content="The exit is to the right, 2 cells away. Where to go?"),
    ]
    reply = backend.complete(messages, Answer, CallOptions(max_tokens=60, retries=0))
    record = reply.record
    assert reply.ok, record
    assert isinstance(reply.value, Answer)
    assert Answer.model_validate_json(record.raw) == reply.value
    assert record.parsed == reply.value.model_dump(mode="json")
    assert record.backend == "llamacpp" and record.model == "gemma-3-270m-q4_k_m.gguf"
    assert 20 < record.input_tokens < 200 and 0 < record.output_tokens <= 60
    assert record.messages[0]["role"] == "system"  # recorded as sent by the caller
    again = backend.complete(messages, Answer, CallOptions(max_tokens=60, retries=0))
    assert again.text == reply.text  # temperature 0, same seed: deterministic
    stopped = backend.complete(
        messages, None, CallOptions(max_tokens=60, timeout_s=1e-6, retries=0)
    )
    assert stopped.record.error_kind == "timeout" and stopped.record.output_tokens <= 2


def test_string_grammar_excludes_raw_control_characters() -> None:
    """The converter's loose string rule is the one replaced (an upstream change would make the
    replacement a no-op silently), and the replaced grammar still compiles."""
    import json

    from llama_cpp.llama_grammar import json_schema_to_gbnf

    schema = json.dumps(Answer.model_json_schema(), sort_keys=True)
    assert llamacpp._LOOSE_CHAR in json_schema_to_gbnf(schema)
    assert llamacpp._grammar(schema) is not None


class Poem(BaseModel):
    poem: str = Field(max_length=40)


@pytest.mark.slow
def test_real_gemma_reply_never_holds_a_raw_newline() -> None:
    """Asked for lines, the base model writes a newline inside the string; under llama-cpp-python's
    own string rule that reply was invalid JSON. The narrowed grammar makes it parse."""
    backend = LlamaCppBackend(n_threads=1)
    ask = "Write a short poem of three lines about a robot, one line per line."
    reply = backend.complete(
        [ChatMessage(role="user", content=ask)], Poem, CallOptions(max_tokens=60, retries=0)
    )
    assert reply.ok, reply.record
    assert not any(ord(c) < 0x20 for c in reply.value.poem)
