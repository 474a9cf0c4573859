"""A tiny stand-in for an Ollama server (stdlib only), speaking the subset the client uses.

``/api/tags`` lists the models the stand-in pretends to have; ``/api/chat`` answers from a queue of
scripted behaviours (then ``default``) and records every request body, so tests check what the
backend sent.

Faults per instance: ``fault`` (a :class:`Behaviour` for every chat request, e.g. a slow reply or
HTTP 429 with a ``Retry-After`` header) overrides the script, and :meth:`StandIn.go_down` closes the
listening socket so that the server refuses connections from then on, as a crashed one does.
``answer_limit`` holds every chat request after that many until ``release`` is set: a test can stop
a client mid-call knowing exactly how far it got, with no timing involved. A request with
``"stream": true`` is answered in Ollama's streamed form (JSON lines).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass
class Behaviour:
    """What the stand-in does for one chat request."""

    content: str = ""
    status: int = 200
    error: str = ""
    delay_s: float = 0.0
    done_reason: str = "stop"
    prompt_eval_count: int = 11
    eval_count: int = 7
    headers: dict[str, str] = field(default_factory=dict)


@dataclass
class StandIn:
    models: list[str]
    script: list[Behaviour] = field(default_factory=list)
    requests: list[dict[str, Any]] = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    host: str = ""
    default: Behaviour = field(default_factory=lambda: Behaviour(content="{}"))
    fault: Behaviour | None = None
    served: int = 0  # chat requests answered with status 200
    active: int = 0  # chat requests being answered now
    peak: int = 0  # the most answered at once
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _server: Any = None
    answer_limit: int | None = None
    release: threading.Event = field(default_factory=threading.Event)
    answered: int = 0  # chat requests admitted (held ones included)

    def admit(self) -> None:
        """Count one chat request; past ``answer_limit`` wait until ``release`` is set."""
        with self._lock:
            self.answered += 1
            held = self.answer_limit is not None and self.answered > self.answer_limit
        if held:
            self.release.wait()

    def next_behaviour(self) -> Behaviour:
        with self._lock:
            if self.fault is not None:
                return self.fault
            return self.script.pop(0) if self.script else self.default

    def go_down(self) -> None:
        """Stop serving and close the socket: further connections are refused."""
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            self._server = None


def _handler(state: StandIn) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # keep test output clean
            pass

        def _send(
            self, status: int, body: dict[str, Any], headers: dict[str, str] | None = None
        ) -> None:
            data = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            for name, value in (headers or {}).items():
                self.send_header(name, value)
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:
            state.paths.append(self.path)
            if self.path == "/api/tags":
                entries = [{"name": m, "model": m, "size": 1, "digest": "0"} for m in state.models]
                self._send(200, {"models": entries})
            else:
                self._send(404, {"error": "404 page not found"})

        def do_POST(self) -> None:
            state.paths.append(self.path)
            length = int(self.headers.get("Content-Length") or 0)
            body = json.loads(self.rfile.read(length) or b"{}")
            if self.path != "/api/chat":
                self._send(404, {"error": "404 page not found"})
                return
            state.requests.append(body)
            if body.get("model") not in state.models:
                model = body.get("model")
                self._send(404, {"error": f'model "{model}" not found, try pulling it first'})
                return
            state.admit()
            step = state.next_behaviour()
            with state._lock:
                state.active += 1
                state.peak = max(state.peak, state.active)
            try:
                if step.delay_s:
                    time.sleep(step.delay_s)
            finally:
                with state._lock:
                    state.active -= 1
            if step.status != 200:
                self._send(step.status, {"error": step.error or "internal error"}, step.headers)
                return
            with state._lock:
                state.served += 1
            final = {
                "model": body["model"],
                "created_at": "2025-01-01T00:00:00Z",
                "message": {"role": "assistant", "content": step.content},
                "done": True,
                "done_reason": step.done_reason,
                "prompt_eval_count": step.prompt_eval_count,
                "eval_count": step.eval_count,
            }
            if body.get("stream"):
                self._stream(final, step.content)
            else:
                self._send(200, final)

        def _stream(self, final: dict[str, Any], content: str) -> None:
            """Ollama's streamed form: one JSON line per piece of the reply (three characters
            here), then a line with ``done`` and the counts."""
            self.send_response(200)
            self.send_header("Content-Type", "application/x-ndjson")
            self.end_headers()
            pieces = [content[i : i + 3] for i in range(0, len(content), 3)]
            for piece in pieces:
                line = {**final, "message": {"role": "assistant", "content": piece}, "done": False}
                for key in ("done_reason", "prompt_eval_count", "eval_count"):
                    line.pop(key)
                self.wfile.write(json.dumps(line).encode() + b"\n")
                self.wfile.flush()
            last = {**final, "message": {"role": "assistant", "content": ""}}
            self.wfile.write(json.dumps(last).encode() + b"\n")
            self.close_connection = True

    return Handler


@contextmanager
def standin_server(
    models: list[str], default: Behaviour | None = None, fault: Behaviour | None = None
) -> Iterator[StandIn]:
    """Run the stand-in on 127.0.0.1 at a free port for the duration of the block."""
    state = StandIn(models=list(models), fault=fault)
    if default is not None:
        state.default = default
    server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(state))
    server.daemon_threads = True
    state._server = server
    state.host = f"http://127.0.0.1:{server.server_address[1]}"
    thread = threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    try:
        yield state
    finally:
        state.release.set()  # let held requests finish so that shutdown does not wait on them
        state.go_down()
        thread.join(timeout=5)
