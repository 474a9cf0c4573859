"""A tiny stand-in for an OpenAI-compatible server (vLLM, llama.cpp server, LM Studio) on
127.0.0.1, stdlib only: ``GET /v1/models`` lists its models, ``POST /v1/chat/completions``
answers from a queue of replies (then ``default``) and records every request body. A request with
``"stream": true`` is answered as server-sent events (one chunk per three characters, the usage
last when ``stream_options.include_usage`` asks for it), as those servers stream."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass
class Reply:
    content: str = "{}"
    finish_reason: str = "stop"
    status: int = 200


@dataclass
class OpenAIStandIn:
    models: list[str]
    script: list[Reply] = field(default_factory=list)
    default: Reply = field(default_factory=Reply)
    requests: list[dict[str, Any]] = field(default_factory=list)
    base_url: str = ""
    lock: threading.Lock = field(default_factory=threading.Lock)

    def next_reply(self) -> Reply:
        with self.lock:
            return self.script.pop(0) if self.script else self.default


def _handler(state: OpenAIStandIn) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:
            pass

        def _send(self, status: int, body: dict[str, Any]) -> None:
            data = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:
            if self.path == "/v1/models":
                data = [{"id": m, "object": "model", "owned_by": "standin"} for m in state.models]
                self._send(200, {"object": "list", "data": data})
            else:
                self._send(404, {"error": {"message": "not found"}})

        def do_POST(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            body = json.loads(self.rfile.read(length) or b"{}")
            if self.path != "/v1/chat/completions":
                self._send(404, {"error": {"message": "not found"}})
                return
            state.requests.append(body)
            if body.get("model") not in state.models:
                self._send(404, {"error": {"message": f"model {body.get('model')} not found"}})
                return
            reply = state.next_reply()
            if reply.status != 200:
                self._send(reply.status, {"error": {"message": "server error"}})
                return
            if body.get("stream"):
                self._stream(body, reply)
                return
            message = {"role": "assistant", "content": reply.content}
            self._send(
                200,
                {
                    "id": f"chatcmpl-{len(state.requests)}",
                    "object": "chat.completion",
                    "created": 0,
                    "model": body["model"],
                    "choices": [
                        {"index": 0, "message": message, "finish_reason": reply.finish_reason}
                    ],
                    "usage": {"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18},
                },
            )

        def _stream(self, body: dict[str, Any], reply: Reply) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.end_headers()
            head = {
                "id": f"chatcmpl-{len(state.requests)}",
                "object": "chat.completion.chunk",
                "created": 0,
                "model": body["model"],
            }

            def event(choices: list[dict[str, Any]], **extra: Any) -> None:
                data = json.dumps({**head, "choices": choices, **extra})
                self.wfile.write(f"data: {data}\n\n".encode())
                self.wfile.flush()

            text = reply.content
            for i in range(0, len(text), 3):
                delta = {"content": text[i : i + 3], **({"role": "assistant"} if i == 0 else {})}
                event([{"index": 0, "delta": delta, "finish_reason": None}])
            event([{"index": 0, "delta": {}, "finish_reason": reply.finish_reason}])
            if (body.get("stream_options") or {}).get("include_usage"):
                usage = {"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18}
                event([], usage=usage)
            self.wfile.write(b"data: [DONE]\n\n")
            self.close_connection = True

    return Handler


@contextmanager
def openai_standin(models: list[str]) -> Iterator[OpenAIStandIn]:
    """Serve on 127.0.0.1 at a free port for the duration of the block."""
    state = OpenAIStandIn(models=list(models))
    server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(state))
    server.daemon_threads = True
    state.base_url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    thread = threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    try:
        yield state
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
