"""A tiny stand-in for an Ollama server (stdlib only), speaking the subset the client uses.

``/api/tags`` lists the models the stand-in pretends to have; ``/api/chat`` answers from a queue of
scripted behaviours and records every request body, so tests check what the backend sent.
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


@dataclass
class StandIn:
    models: list[str]
    script: list[Behaviour] = field(default_factory=list)
    requests: list[dict[str, Any]] = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    host: str = ""

    def next_behaviour(self) -> Behaviour:
        return self.script.pop(0) if self.script else Behaviour(content="{}")


def _handler(state: StandIn) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # keep test output clean
            pass

        def _send(self, status: int, body: dict[str, Any]) -> None:
            data = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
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
            step = state.next_behaviour()
            if step.delay_s:
                time.sleep(step.delay_s)
            if step.status != 200:
                self._send(step.status, {"error": step.error or "internal error"})
                return
            self._send(
                200,
                {
                    "model": body["model"],
                    "created_at": "2025-01-01T00:00:00Z",
                    "message": {"role": "assistant", "content": step.content},
                    "done": True,
                    "done_reason": step.done_reason,
                    "prompt_eval_count": step.prompt_eval_count,
                    "eval_count": step.eval_count,
                },
            )

    return Handler


@contextmanager
def standin_server(models: list[str]) -> Iterator[StandIn]:
    """Run the stand-in on 127.0.0.1 at a free port for the duration of the block."""
    state = StandIn(models=list(models))
    server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(state))
    server.daemon_threads = True
    state.host = f"http://127.0.0.1:{server.server_address[1]}"
    thread = threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    try:
        yield state
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
