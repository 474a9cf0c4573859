"""The record/replay cache: a second identical run makes zero backend calls, equal records."""

from __future__ import annotations

import multiprocessing
from pathlib import Path

import pytest
from pydantic import BaseModel, Field

from escagent.backends import CallOptions, ChatMessage, ScriptedBackend
from escagent.backends.cache import CachedBackend, CacheMiss, ReplayStore, cache_key
from escagent.backends.scripted import ScriptItem
from escagent.types import LLMCall


class Move(BaseModel):
    plan: str = Field(max_length=100)
    actionSeq: list[int] = Field(max_length=10)


def prompts(n: int) -> list[list[ChatMessage]]:
    return [
        [ChatMessage(role="system", content="sys"), ChatMessage(role="user", content=f"turn {i}")]
        for i in range(n)
    ]


def script() -> list[ScriptItem]:
    return [
        {"plan": "a", "actionSeq": [0]},
        "broken {",
        {"plan": "c", "actionSeq": [2, 2]},
        "\ud800 lone surrogate",
    ]


def run(backend: CachedBackend) -> list[LLMCall]:
    return [backend.complete(m, Move, CallOptions(retries=0)).record for m in prompts(4)]


def test_second_run_makes_zero_calls_and_reproduces_records(tmp_path: Path) -> None:
    path = tmp_path / "cache.sqlite"
    first_inner = ScriptedBackend(script())
    first = run(CachedBackend(first_inner, path))
    assert first_inner.call_count == 4 and not any(r.cached for r in first)
    assert [r.error_kind for r in first] == [None, "invalid_json", None, "invalid_json"]

    replay_inner = ScriptedBackend([])  # would raise ScriptExhausted if it were called
    replay = CachedBackend(replay_inner, path, mode="read")
    second = run(replay)
    assert replay_inner.call_count == 0 and replay.hits == 4
    assert all(r.cached for r in second)
    assert [r.model_copy(update={"cached": False}) for r in second] == first
    value = replay.complete(prompts(1)[0], Move, CallOptions(retries=0)).value
    assert value == Move(plan="a", actionSeq=[0])


def test_key_covers_messages_schema_options_and_model(tmp_path: Path) -> None:
    backend = ScriptedBackend([], model="m1")
    msgs = prompts(1)[0]
    base = cache_key(backend, msgs, Move, CallOptions())
    assert base == cache_key(ScriptedBackend([], model="m1"), msgs, Move, CallOptions())
    assert base == cache_key(
        backend, msgs, Move, CallOptions(timeout_s=1)
    )  # waiting is not content
    assert base != cache_key(backend, prompts(2)[1], Move, CallOptions())
    assert base != cache_key(backend, msgs, None, CallOptions())
    assert base != cache_key(backend, msgs, Move, CallOptions(seed=1))
    assert base != cache_key(backend, msgs, Move, CallOptions(extra={"top_k": 2}))
    assert base != cache_key(ScriptedBackend([], model="m2"), msgs, Move, CallOptions())


def test_modes(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    msgs = prompts(1)[0]
    with pytest.raises(CacheMiss, match="read-write"):
        CachedBackend(ScriptedBackend([]), path, mode="read").complete(msgs, Move)
    writer_inner = ScriptedBackend([{"plan": "1", "actionSeq": []}, {"plan": "2", "actionSeq": []}])
    writer = CachedBackend(writer_inner, path, mode="write")
    writer.complete(msgs, Move)
    assert writer.complete(msgs, Move).value == Move(plan="2", actionSeq=[])  # write always calls
    assert writer_inner.call_count == 2 and len(ReplayStore(path)) == 1
    reader = CachedBackend(ScriptedBackend([]), path, mode="read-write")
    assert reader.complete(msgs, Move).value == Move(plan="2", actionSeq=[])  # refreshed entry
    off_inner = ScriptedBackend(["x"])
    CachedBackend(off_inner, tmp_path / "unused.sqlite", mode="off").complete(msgs)
    assert off_inner.call_count == 1 and not (tmp_path / "unused.sqlite").exists()
    with pytest.raises(ValueError, match="cache mode"):
        CachedBackend(ScriptedBackend([]), path, mode="sometimes")  # type: ignore[arg-type]


def test_transient_failures_are_not_stored(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    msgs = prompts(1)[0]
    inner = ScriptedBackend([TimeoutError("slow"), {"plan": "ok", "actionSeq": []}])
    cached = CachedBackend(inner, path)
    assert cached.complete(msgs, Move, CallOptions(retries=0)).record.error_kind == "timeout"
    assert cached.complete(msgs, Move, CallOptions(retries=0)).ok and inner.call_count == 2
    assert cached.complete(msgs, Move, CallOptions(retries=0)).record.cached


def _writer(path: str, worker: int) -> None:
    replies = [{"plan": f"{worker}-{i}", "actionSeq": []} for i in range(25)]
    backend = CachedBackend(ScriptedBackend(replies), path)
    for i in range(25):
        msgs = [ChatMessage(role="user", content=f"worker {worker} call {i}")]
        backend.complete(msgs, Move, CallOptions(retries=0))


def test_several_processes_write_one_file(tmp_path: Path) -> None:
    path = str(tmp_path / "shared.sqlite")
    context = multiprocessing.get_context("fork")
    workers = [context.Process(target=_writer, args=(path, w)) for w in range(3)]
    for proc in workers:
        proc.start()
    for proc in workers:
        proc.join(timeout=60)
        assert proc.exitcode == 0
    assert len(ReplayStore(path)) == 75
    msgs = [ChatMessage(role="user", content="worker 2 call 24")]
    reply = CachedBackend(ScriptedBackend([]), path, mode="read").complete(
        msgs, Move, CallOptions(retries=0)
    )
    assert reply.value == Move(plan="2-24", actionSeq=[])
