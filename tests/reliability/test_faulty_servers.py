"""Faulty servers (issue 18, items 6 and 8): a timeout bounds the whole call for every agent, and
an episode whose every call failed says so (record, JSON, exit code). Servers on 127.0.0.1 only."""

from __future__ import annotations

import json
import socketserver
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from escagent.agents.discovery import DiscoveryAgent
from escagent.agents.feedback import FeedbackAgent
from escagent.agents.single_shot import SingleShotAgent
from escagent.backends import CallOptions
from escagent.backends.ollama import OllamaBackend
from escagent.cli import app

from ..backends.ollama_standin import Behaviour, standin_server

pytest.importorskip("ollama")


@contextmanager
def trickle_server() -> Iterator[str]:
    """An HTTP server that answers every request with headers and then one byte every 0.2 s,
    never finishing (until the block ends): each read succeeds, the call never does."""
    stop = threading.Event()

    class Handler(socketserver.BaseRequestHandler):
        def handle(self) -> None:
            self.request.recv(65536)
            head = b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
            self.request.sendall(head + b"Content-Length: 1000000\r\n\r\n")
            while not stop.wait(0.2):
                try:
                    self.request.sendall(b" ")
                except OSError:
                    return

    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        stop.set()
        server.shutdown()
        server.server_close()


def _backend(host: str) -> OllamaBackend:
    backend = OllamaBackend(model="m", host=host)
    backend._sleep = lambda seconds: None  # type: ignore[method-assign]  # no backoff waits
    return backend


def _bounded(fn: Any, limit_s: float = 120.0) -> Any:
    """Run ``fn`` in a thread; fail (instead of hanging the suite) if it never returns."""
    box: dict[str, Any] = {}
    worker = threading.Thread(target=lambda: box.setdefault("value", fn()), daemon=True)
    worker.start()
    worker.join(limit_s)
    assert not worker.is_alive(), "the call was not bounded by its timeout"
    return box["value"]


def test_a_trickling_server_cannot_outlast_the_timeout() -> None:
    with trickle_server() as host:
        backend = _backend(host)
        options = CallOptions(timeout_s=0.5, retries=0, transient_retries=0)
        messages = [{"role": "user", "content": "x"}]
        reply = _bounded(lambda: backend.complete(messages, None, options))
        assert reply.record.error_kind == "timeout"
        assert "whole call" in str(reply.record.error)


@pytest.mark.parametrize("agent", ["feedback", "discovery", "single-shot"])
def test_every_agent_takes_a_timeout_and_says_when_every_call_failed(
    agent: str, tmp_path: Path
) -> None:
    with trickle_server() as host:
        options: dict[str, Any] = {"backend": _backend(host), "timeout_s": 0.5, "retries": 0}
        if agent == "single-shot":
            instance: Any = SingleShotAgent(**options)
        elif agent == "feedback":
            instance = FeedbackAgent(llm_calls=2, **options)
        else:
            instance = DiscoveryAgent(llm_calls=2, memory_db=str(tmp_path / "m.db"), **options)
        record = _bounded(lambda: instance.run("lvl_1", seed=0))
    assert record.extra["error_kind"] == "all_calls_failed"
    assert set(record.extra["call_errors"]) == {"timeout"}
    assert "every model call failed" in str(record.error) and not record.completed


@pytest.mark.parametrize(
    "fault",
    [
        Behaviour(status=500, error="boom"),
        Behaviour(status=429, error="slow down", headers={"Retry-After": "0"}),
        Behaviour(content="this is not JSON at all"),
    ],
    ids=["http-500", "http-429", "garbage"],
)
def test_a_run_whose_every_call_failed_exits_non_zero(fault: Behaviour) -> None:
    with standin_server(["m"], fault=fault) as server:
        result = CliRunner().invoke(
            app,
            [
                "run", "--agent", "feedback", "--level", "lvl_1", "--llm-calls", "2",
                "--backend", "ollama", "--model", "m", "--backend-opt", f"host={server.host}",
                "--retries", "0", "--format", "json", "--no-png",
            ],
        )  # fmt: skip
    assert result.exit_code == 1, result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["error_kind"] == "all_calls_failed" and summary["error"]
    assert "every model call failed" in result.stderr


def test_an_episode_with_one_good_call_is_a_result() -> None:
    from escagent.backends import ScriptedBackend

    good = {"actions": [{"skill": "go_to", "x": 19, "y": 8}]}
    agent = FeedbackAgent(backend=ScriptedBackend(["garbage", good]), retries=0)
    record = agent.run("lvl_1", seed=0)
    assert record.completed and record.error is None and "error_kind" not in record.extra
