"""Watching model calls (the CLI's spinner): a watcher hears every call start and end and the
streamed token counts of the backends that stream; a watched call is the same call with the same
record as an unwatched one (streaming never reaches a record)."""

from __future__ import annotations

import json
import threading
from typing import Any

import pytest
from pydantic import BaseModel, Field

from escagent.backends import CallOptions, ChatMessage, ScriptedBackend, make_backend
from escagent.backends.deadline import call_within
from escagent.backends.watch import stream_progress, watched, watching_calls

from .ollama_standin import Behaviour, standin_server
from .openai_standin import Reply, openai_standin


class Move(BaseModel):
    plan: str = Field(max_length=200)
    actionSeq: list[int] = Field(max_length=20)


MESSAGES = [ChatMessage(role="system", content="sys"), ChatMessage(role="user", content="go")]
REPLY = json.dumps({"plan": "go right along the corridor", "actionSeq": [0] * 14})
#: Fields that differ between any two calls (time), not between watched and unwatched ones.
TIMED = {"latency_s"}


class Recorder:
    """A watcher that keeps what it was told, from whatever thread."""

    def __init__(self) -> None:
        self.events: list[tuple[str, Any]] = []
        self.lock = threading.Lock()

    def call_started(self, backend: str, model: str) -> None:
        with self.lock:
            self.events.append(("start", (backend, model)))

    def call_tokens(self, tokens: int) -> None:
        with self.lock:
            self.events.append(("tokens", tokens))

    def call_not_streamed(self) -> None:
        with self.lock:
            self.events.append(("not_streamed", None))

    def call_ended(self) -> None:
        with self.lock:
            self.events.append(("end", None))

    def tokens(self) -> list[int]:
        return [n for kind, n in self.events if kind == "tokens"]


def _same_record(a: Any, b: Any) -> None:
    left, right = a.model_dump(), b.model_dump()
    for key in TIMED:
        left.pop(key), right.pop(key)
    assert left == right


def test_nothing_is_watched_without_a_watcher() -> None:
    assert not watched()
    stream_progress(5)  # a no-op, not an error
    backend = ScriptedBackend([REPLY])
    assert backend.complete(MESSAGES, Move).ok


def test_a_watcher_hears_start_and_end_of_every_call_retries_included() -> None:
    seen = Recorder()
    backend = ScriptedBackend(["not json", REPLY, REPLY])
    with watching_calls(seen):
        first = backend.complete(MESSAGES, Move, CallOptions(retries=1))
        second = backend.complete(MESSAGES, Move)
    assert first.ok and first.record.retries == 1 and second.ok
    kinds = [kind for kind, _ in seen.events]
    # the scripted backend does not stream: it says so, and its count comes as the call ends
    assert kinds == ["start", "not_streamed", "tokens", "end"] * 2
    assert seen.events[0] == ("start", ("scripted", backend.model))
    assert seen.tokens() == [first.record.output_tokens, second.record.output_tokens]
    assert not watched()  # the block is over


def test_counts_add_up_over_attempts_and_stop_after_the_call() -> None:
    seen = Recorder()

    class Streaming(ScriptedBackend):
        streams = True

        def _generate(self, messages: Any, json_schema: Any, options: CallOptions) -> Any:
            def produce() -> Any:
                for n in range(1, 4):
                    stream_progress(n)  # from the call's own thread
                return super(Streaming, self)._generate(messages, json_schema, options)

            return call_within(produce, 30.0, "streaming")

    backend = Streaming(["not json", REPLY])
    with watching_calls(seen):
        reply = backend.complete(MESSAGES, Move, CallOptions(retries=1))
        stream_progress(99)  # between calls: nobody's tokens
    assert reply.ok
    bad = ScriptedBackend(["not json"]).complete(MESSAGES, Move, CallOptions(retries=0))
    done_first = bad.record.output_tokens  # what the first attempt generated
    assert done_first > 0
    assert seen.tokens()[:3] == [1, 2, 3]
    assert seen.tokens()[3:] == [done_first + n for n in (1, 2, 3)]  # streamed: no end count
    assert 99 not in seen.tokens()


def test_ollama_streams_when_watched_and_records_the_same() -> None:
    with standin_server(["tiny:1b"], default=Behaviour(content=REPLY, eval_count=9)) as server:
        backend = make_backend("ollama", model="tiny:1b", host=server.host)
        plain = backend.complete(MESSAGES, Move, CallOptions(retries=0))
        seen = Recorder()
        with watching_calls(seen):
            streamed = backend.complete(MESSAGES, Move, CallOptions(retries=0))
        assert [r.get("stream") for r in server.requests] == [False, True]
    assert plain.ok and streamed.ok and streamed.value == plain.value
    _same_record(plain.record, streamed.record)
    pieces = -(-len(REPLY) // 3)  # the stand-in streams three characters a chunk
    assert seen.tokens() == list(range(1, pieces + 2))  # and a final chunk with the counts
    assert (streamed.record.output_tokens, streamed.record.input_tokens) == (9, 11)


def test_ollama_stream_cut_at_the_token_limit_is_truncated_as_unstreamed() -> None:
    cut = Behaviour(content=REPLY[:20], done_reason="length")
    with standin_server(["tiny:1b"], default=cut) as server:
        backend = make_backend("ollama", model="tiny:1b", host=server.host)
        plain = backend.complete(MESSAGES, Move, CallOptions(retries=0))
        with watching_calls(Recorder()):
            streamed = backend.complete(MESSAGES, Move, CallOptions(retries=0))
    assert plain.record.error_kind == streamed.record.error_kind == "truncated"
    _same_record(plain.record, streamed.record)


def test_openai_streams_when_watched_and_records_the_same() -> None:
    pytest.importorskip("langchain_openai", reason="the optional extra 'openai' is not installed")
    with openai_standin(["qwen2.5-7b"]) as server:
        server.default = Reply(content=REPLY)
        backend = make_backend("openai", model="qwen2.5-7b", base_url=server.base_url)
        options = CallOptions(temperature=0.2, seed=9, max_tokens=64, retries=0)
        plain = backend.complete(MESSAGES, Move, options)
        seen, seen_text = Recorder(), Recorder()
        with watching_calls(seen):
            streamed = backend.complete(MESSAGES, Move, options)
        with watching_calls(seen_text):
            text = backend.complete(MESSAGES, None, options)
        assert [bool(r.get("stream")) for r in server.requests] == [False, True, True]
    assert plain.ok and streamed.ok and streamed.value == plain.value, streamed.record
    _same_record(plain.record, streamed.record)
    assert text.ok and text.text == REPLY and text.record.output_tokens == 7
    for tokens in (seen.tokens(), seen_text.tokens()):
        assert tokens == sorted(tokens) and max(tokens) >= len(REPLY) // 3


@pytest.mark.slow
def test_llamacpp_reports_every_generated_token() -> None:
    pytest.importorskip("llama_cpp", reason="the optional extra 'embedded' is not installed")
    backend = make_backend("llamacpp", n_threads=1)
    options = CallOptions(max_tokens=12, retries=0)
    plain = backend.complete(MESSAGES, None, options)
    seen = Recorder()
    with watching_calls(seen):
        watched_reply = backend.complete(MESSAGES, None, options)
    _same_record(plain.record, watched_reply.record)
    tokens = seen.tokens()
    assert tokens == sorted(tokens) and 0 < max(tokens) <= watched_reply.record.output_tokens + 1
    assert len(tokens) >= watched_reply.record.output_tokens


def _unstreamed_chat_model(*replies: str) -> Any:
    """A LangChain chat model that cannot stream (no ``streaming`` field), reporting usage."""
    from langchain_core.language_models.fake_chat_models import GenericFakeChatModel
    from langchain_core.messages import AIMessage

    usage = {"input_tokens": 30, "output_tokens": 17, "total_tokens": 47}
    messages = [AIMessage(content=r, usage_metadata=usage) for r in replies]
    return GenericFakeChatModel(messages=iter(messages))


def test_langchain_model_without_streaming_says_so_and_counts_at_the_end() -> None:
    model = _unstreamed_chat_model("not json", REPLY)
    assert "streaming" not in type(model).model_fields
    backend = make_backend("langchain", chat_model=model, model="fake-1", structured="text")
    seen = Recorder()
    with watching_calls(seen):
        reply = backend.complete(MESSAGES, Move, CallOptions(retries=1))
    assert reply.ok and reply.record.output_tokens == 34  # two attempts of 17
    assert seen.events == [
        ("start", ("langchain", "fake-1")),
        ("not_streamed", None),
        ("tokens", 34),  # the replies' usage, as the record counts it
        ("end", None),
    ]
