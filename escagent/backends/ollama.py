"""``ollama``: a model served by an Ollama server, through the official ``ollama`` Python client.

The host comes from the ``host`` argument, else the ``OLLAMA_HOST`` environment variable, else
``http://127.0.0.1:11434`` (the client's own rule). Structured replies pass the JSON schema of the
response model as Ollama's ``format``, which the server enforces while decoding. ``CallOptions`` map
onto Ollama options: ``temperature``, ``seed``, ``num_ctx``, ``max_tokens`` -> ``num_predict``;
``options.extra`` entries are passed as further Ollama options (``top_k``, ``repeat_penalty``, ...).
``timeout_s`` bounds each request as a whole (not each read: a trickling server cannot hold it).
A watched call (:mod:`.watch`, the CLI's spinner) is streamed, each chunk one token, and its
final chunk carries the same counts and stop reason as an unstreamed reply; unwatched calls are
not streamed.

Every call records the server it went to. A timeout, HTTP 429/5xx or a dropped connection is a
failure of the server, retried after a backoff that honours the server's ``Retry-After`` (see
:mod:`escagent.backends.base`).

A server that cannot be reached and a model that is not pulled raise
:class:`~escagent.backends.base.BackendUnavailable` with the command that fixes it
(``ollama serve``, ``ollama pull <model>``); every other failure (HTTP 5xx, a dropped connection,
a timeout) is recorded on the call and retried as the options say.
"""

from __future__ import annotations

import email.utils
import os
import threading
import time
from typing import Any

from .base import Backend, BackendUnavailable, CallOptions, ChatMessage, Generation, GenerationError
from .deadline import call_within
from .watch import stream_progress, watched

DEFAULT_MODEL = "qwen2.5:14b"
DEFAULT_HOST = "http://127.0.0.1:11434"
#: Timeout of the availability check (seconds); it must stay quick.
CHECK_TIMEOUT_S = 2.0


def resolve_host(host: str | None) -> str:
    """The host the client will talk to: argument, then ``OLLAMA_HOST``, then the default."""
    return host or os.environ.get("OLLAMA_HOST") or DEFAULT_HOST


def _not_pulled(model: str, host: str) -> BackendUnavailable:
    return BackendUnavailable(
        f"model {model!r} is not available on the Ollama server at {host}; run: ollama pull {model}"
    )


def _unreachable(host: str) -> BackendUnavailable:
    return BackendUnavailable(
        f"cannot reach an Ollama server at {host}; start one with: ollama serve "
        "(or set OLLAMA_HOST / the backend's host to where it runs)"
    )


def parse_retry_after(value: str | None, now: float | None = None) -> float | None:
    """Seconds to wait from an HTTP ``Retry-After`` value (delay seconds or an HTTP date);
    None when absent or unreadable."""
    if not value:
        return None
    value = value.strip()
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    return max(0.0, when.timestamp() - (time.time() if now is None else now))


def _client(host: str | None, timeout_s: float | None, event_hooks: Any = None) -> Any:
    try:
        import ollama
    except ImportError:
        raise BackendUnavailable(
            "the ollama client is not installed; run: .venv/bin/pip install ollama"
        ) from None
    if event_hooks:
        return ollama.Client(host=host, timeout=timeout_s, event_hooks=event_hooks)
    return ollama.Client(host=host, timeout=timeout_s)


class OllamaBackend(Backend):
    """A model on an Ollama server (``model`` as Ollama names it, e.g. ``qwen2.5:14b``)."""

    name = "ollama"
    remote = True
    streams = True

    def __init__(
        self, model: str = DEFAULT_MODEL, host: str | None = None, keep_alive: str | None = None
    ) -> None:
        self.model = model
        self.host = resolve_host(host)
        self.keep_alive = keep_alive
        self._clients: dict[float | None, Any] = {}
        self._last = threading.local()  # the Retry-After of this thread's last response

    @property
    def server(self) -> str | None:
        return self.host

    def _client_for(self, timeout_s: float | None) -> Any:
        if timeout_s not in self._clients:
            hooks = {"response": [self._note_response]}
            self._clients[timeout_s] = _client(self.host, timeout_s, hooks)
        return self._clients[timeout_s]

    def _note_response(self, response: Any) -> None:
        self._last.retry_after = parse_retry_after(response.headers.get("retry-after"))

    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        """One chat request, bounded as a whole by ``timeout_s`` (httpx bounds each read only:
        a server trickling bytes would hold it for ever)."""
        try:
            return call_within(
                lambda: self._chat(messages, json_schema, options), options.timeout_s, "Ollama"
            )
        except TimeoutError as err:
            self._clients.pop(options.timeout_s, None)  # its connection is still held
            raise GenerationError("timeout", str(err)) from None

    def _chat(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        import httpx
        import ollama

        ollama_options: dict[str, Any] = {
            "temperature": options.temperature,
            "seed": options.seed,
            **({"num_ctx": options.num_ctx} if options.num_ctx else {}),
            **({"num_predict": options.max_tokens} if options.max_tokens else {}),
            **options.extra,
        }
        self._last.retry_after = None
        stream = watched()
        try:
            response = self._client_for(options.timeout_s).chat(
                model=self.model,
                messages=[{"role": m.role, "content": m.content} for m in messages],
                format=json_schema,
                options=ollama_options,
                keep_alive=self.keep_alive,
                stream=stream,
            )
            if stream:
                response = _joined(response)
        except ConnectionError:
            raise _unreachable(self.host) from None
        except httpx.ConnectTimeout:
            raise _unreachable(self.host) from None
        except httpx.TimeoutException:
            raise GenerationError(
                "timeout", f"Ollama did not answer within timeout_s={options.timeout_s}"
            ) from None
        except ollama.ResponseError as err:
            if err.status_code == 404 and "not found" in str(err.error).lower():
                raise _not_pulled(self.model, self.host) from None
            raise GenerationError(
                "backend_error",
                f"Ollama HTTP {err.status_code}: {err.error}"[:400],
                retry_after=getattr(self._last, "retry_after", None),
            ) from None
        except httpx.HTTPError as err:
            raise GenerationError("backend_error", f"Ollama: {type(err).__name__}: {err}") from None
        return Generation(
            text=response.message.content or "",
            input_tokens=int(response.prompt_eval_count or 0),
            output_tokens=int(response.eval_count or 0),
            stopped="length" if response.done_reason == "length" else "stop",
        )

    def _identity(self) -> dict[str, Any]:
        return {}


def _joined(chunks: Any) -> Any:
    """A streamed chat reply read to its end as one reply: the text joined, the counts and stop
    reason of the final chunk; the number of chunks so far is reported as tokens."""
    import ollama

    parts: list[str] = []
    last: Any = None
    for n, chunk in enumerate(chunks, start=1):
        parts.append(chunk.message.content or "")
        last = chunk
        stream_progress(n)
    if last is None:
        raise GenerationError("backend_error", "Ollama ended the stream without a reply")
    message = ollama.Message(role="assistant", content="".join(parts))
    return last.model_copy(update={"message": message})


def _model_names(listing: Any) -> set[str]:
    names: set[str] = set()
    for entry in getattr(listing, "models", None) or []:
        name = getattr(entry, "model", None) or ""
        names.add(name)
        if name.endswith(":latest"):
            names.add(name[: -len(":latest")])
    return names


def availability(**kwargs: Any) -> tuple[bool, str]:
    """Quick check (``CHECK_TIMEOUT_S``): server reachable and the model pulled."""
    import importlib.util

    if importlib.util.find_spec("ollama") is None:
        return False, "the ollama client is not installed (.venv/bin/pip install ollama)"
    import httpx
    import ollama

    host = resolve_host(kwargs.get("host"))
    model = kwargs.get("model") or DEFAULT_MODEL
    try:
        listing = _client(host, CHECK_TIMEOUT_S).list()
    except (ConnectionError, httpx.TimeoutException, httpx.TransportError):
        return False, f"no Ollama server at {host} (run: ollama serve)"
    except ollama.ResponseError as err:
        return False, f"Ollama server at {host} answered HTTP {err.status_code}: {err.error}"
    if model not in _model_names(listing):
        return (
            False,
            f"server at {host} is up but {model!r} is not pulled (run: ollama pull {model})",
        )
    return True, f"{model} on {host}"
