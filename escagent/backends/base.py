"""The one interface every planner talks to: messages in, a validated reply and a call record out.

A planner builds a list of :class:`ChatMessage` and calls
``backend.complete(messages, schema, options)``, where ``schema`` is the pydantic class the reply
must satisfy (or ``None`` for free text). It gets a :class:`Reply` back:

* ``reply.value``: the validated instance of ``schema`` (``None`` when the reply was bad, or when no
  schema was asked for),
* ``reply.text``: the model's raw text,
* ``reply.record``: an :class:`escagent.types.LLMCall` with everything an experiment log needs
  (model, messages, raw reply, parsed reply or the reason it failed, tokens, latency, retries,
  cache hit).

``complete`` never raises because of what a model said or how long it took. An empty reply,
unparseable JSON, wrong types, a reply that fails validation, a timeout or a transient server error
all come back as ``value=None`` with ``record.error_kind``/``record.error`` saying what went wrong,
after at most ``options.retries`` further attempts (the record keeps the last attempt's text and
error, the number of retries, and tokens and latency summed over all attempts). A backend that talks
to a server (``remote = True``) also retries a failure of the *server* (timeout, HTTP 429/5xx,
dropped connection) up to ``options.transient_retries`` times, after an exponential backoff with
full jitter (``backoff_s * 2**n``, capped at ``backoff_max_s``) or the server's ``Retry-After``
when it sent one, and never waiting more than ``retry_budget_s`` in all; such a retry keeps the
seed (no reply was had). The record says which server answered, how long was waited and how many
attempts the server turned away (``throttled``). It raises
:class:`BackendUnavailable` only when the backend cannot work at all here (package missing, server
down, model not pulled, model file absent); the message says what to run.

Writing a backend: subclass :class:`Backend`, set ``name``, set ``self.model`` in ``__init__`` and
implement :meth:`Backend._generate` (messages, the JSON schema to constrain decoding with or
``None``, options -> :class:`Generation`). Retries, parsing, validation, timing and the record are
done here, identically for every backend.
"""

from __future__ import annotations

import random
import time
import weakref
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar, overload

from pydantic import BaseModel, ConfigDict, Field

from escagent.textsafety import storable
from escagent.types import LLMCall

from .schema import (
    DEFAULT_MAX_ITEMS,
    DEFAULT_MAX_STRING,
    MAX_REPLY_CHARS,
    ParseResult,
    bounded_json_schema,
    parse_reply,
)
from .watch import metered_call

ModelT = TypeVar("ModelT", bound=BaseModel)
Role = Literal["system", "user", "assistant"]

#: Error kinds a reply can fail with, and what each means.
ERROR_KINDS: dict[str, str] = {
    "empty": "the model returned nothing but whitespace",
    "too_long": "the reply was longer than the parser accepts (schema.MAX_REPLY_CHARS); not parsed",
    "invalid_json": "no JSON could be read from the reply",
    "truncated": "generation stopped at max_tokens or the time limit before the JSON was complete",
    "schema": "the JSON did not match the response model (shape, types or a validator)",
    "timeout": "the backend did not answer within options.timeout_s",
    "backend_error": "the backend failed for this call (HTTP error, model error); may be transient",
}
#: Failures worth retrying are all of them: a later attempt uses another seed.
#: Failures that describe the backend rather than the reply are never written to a replay cache.
TRANSIENT_KINDS = frozenset({"timeout", "backend_error"})


_JITTER = random.Random()


def backoff_wait(retry: int, options: CallOptions, retry_after: float | None = None) -> float:
    """Seconds to wait before transient retry number ``retry`` (0 = the first): the server's
    ``Retry-After`` when it gave one, else a uniformly random wait up to ``backoff_s * 2**retry``
    capped at ``backoff_max_s`` ("full jitter": clients that failed together do not come back
    together)."""
    if retry_after is not None and retry_after >= 0:
        return float(retry_after)
    ceiling = min(options.backoff_max_s, options.backoff_s * (2.0**retry))
    return _JITTER.uniform(0.0, ceiling)


class BackendError(Exception):
    """A problem with the backend itself (not with a reply); ``complete`` lets it propagate."""


class BackendUnavailable(BackendError):
    """The backend cannot work here at all; the message says what to install, start or pull."""


class GenerationError(Exception):
    """Raised by a :meth:`Backend._generate` hook for a failed call that is not the backend's end.

    ``kind`` is one of :data:`ERROR_KINDS` (usually ``timeout`` or ``backend_error``); ``text`` is
    whatever partial reply there was.
    """

    def __init__(
        self,
        kind: str,
        message: str,
        text: str = "",
        input_tokens: int = 0,
        output_tokens: int = 0,
        retry_after: float | None = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.text = text
        self.input_tokens = input_tokens
        self.output_tokens = output_tokens
        #: seconds the server asked to wait before the next attempt (HTTP ``Retry-After``)
        self.retry_after = retry_after


class ChatMessage(BaseModel):
    """One chat turn."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    role: Role
    content: str


class CallOptions(BaseModel):
    """Per-call decoding options. ``None`` means "the backend's own default".

    ``retries`` is the number of *further* attempts after a failed one (0: one attempt only).
    Attempt ``i`` uses ``seed + i`` so a deterministic model can answer differently.
    ``transient_retries``, ``backoff_s``, ``backoff_max_s`` and ``retry_budget_s`` govern the
    retries of a server's failures on remote backends (see the module docstring).
    ``strict_json`` accepts only a reply that is JSON as a whole (no code fence or prose around
    it). ``extra`` passes backend-specific settings through unchanged (e.g. Ollama ``top_k``,
    llama.cpp ``repeat_penalty``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    temperature: float = 0.0
    seed: int = 0
    max_tokens: int | None = None
    timeout_s: float | None = 300.0
    num_ctx: int | None = None
    retries: int = Field(default=1, ge=0, le=20)
    transient_retries: int = Field(default=4, ge=0, le=50)
    backoff_s: float = Field(default=0.5, ge=0.0)
    backoff_max_s: float = Field(default=30.0, ge=0.0)
    retry_budget_s: float = Field(default=120.0, ge=0.0)
    strict_json: bool = False
    extra: dict[str, Any] = Field(default_factory=dict)


@dataclass(frozen=True)
class Generation:
    """What a backend hook returns for one attempt.

    ``stopped`` is ``"length"`` when generation hit ``max_tokens`` (or a time limit), else
    ``"stop"``; it turns a broken JSON reply into the more precise error kind ``truncated``.
    """

    text: str
    input_tokens: int = 0
    output_tokens: int = 0
    stopped: str = "stop"


@dataclass(frozen=True)
class Reply(Generic[ModelT]):
    """The result of :meth:`Backend.complete`."""

    value: ModelT | None
    text: str
    record: LLMCall

    @property
    def ok(self) -> bool:
        """True when the call succeeded (a valid instance, or non-empty text without a schema)."""
        return self.record.error_kind is None


MessagesIn = Sequence[ChatMessage | dict[str, str]]


def as_messages(messages: MessagesIn) -> list[ChatMessage]:
    """Accept :class:`ChatMessage` objects or ``{"role", "content"}`` dicts."""
    out = [m if isinstance(m, ChatMessage) else ChatMessage.model_validate(m) for m in messages]
    if not out:
        raise ValueError("complete() needs at least one message")
    return out


#: Response class -> (bounded?, max_string, max_items) -> its JSON schema; weak, so that the
#: classes planners build per episode are not kept alive.
_SCHEMAS: weakref.WeakKeyDictionary[type[BaseModel], dict[tuple[bool, int, int], dict[str, Any]]]
_SCHEMAS = weakref.WeakKeyDictionary()


def _kept(text: str) -> str:
    """The reply text as the record keeps it: storable, and at most :data:`MAX_REPLY_CHARS`
    characters (a longer one is cut, with a note saying how long it was)."""
    text = storable(text)
    if len(text) <= MAX_REPLY_CHARS:
        return text
    return text[:MAX_REPLY_CHARS] + f"\n[... cut: the reply had {len(text)} characters]"


class Backend(ABC):
    """Base class of every backend; see the module docstring for the contract."""

    #: Registry name, e.g. ``"llamacpp"``; also written into every record.
    name: str = "backend"
    #: Whether schemas handed to the model get ``maxLength``/``maxItems`` bounds added (see
    #: :func:`escagent.backends.schema.bounded_json_schema`). Grammar-constrained backends need it.
    bound_schemas: bool = False
    max_string: int = DEFAULT_MAX_STRING
    max_items: int = DEFAULT_MAX_ITEMS

    model: str = ""
    #: Whether the backend talks to a server: its timeouts and HTTP failures are then retried
    #: with backoff (``transient_retries``), apart from ``retries`` (bad replies).
    remote: bool = False
    #: Whether a watched call reports its tokens as they are generated (:mod:`.watch`); the
    #: others tell the watcher the call is not streamed, and the count when it ends.
    streams: bool = False

    @property
    def server(self) -> str | None:
        """The address of the server calls go to (recorded on every call), if any."""
        return None

    @overload
    def complete(
        self, messages: MessagesIn, schema: type[ModelT], options: CallOptions | None = None
    ) -> Reply[ModelT]: ...

    @overload
    def complete(
        self, messages: MessagesIn, schema: None = None, options: CallOptions | None = None
    ) -> Reply[BaseModel]: ...

    def complete(
        self,
        messages: MessagesIn,
        schema: type[BaseModel] | None = None,
        options: CallOptions | None = None,
    ) -> Reply[Any]:
        """Ask the model; return the validated reply (or the reason there is none) and its record.

        Raises :class:`BackendUnavailable` only when the backend cannot work here at all.
        """
        msgs = as_messages(messages)
        opts = options or CallOptions()
        json_schema = self._model_schema(schema)
        with metered_call(self.name, self.model) as meter:
            if meter is not None and not self.streams:
                meter.not_streamed()
            started = time.perf_counter()
            tokens_in = tokens_out = 0
            attempt = 0  # retries after a bad reply (each shifts the seed)
            transient = 0  # retries after a server failure (remote backends: same seed, backoff)
            throttled = 0
            waited = 0.0
            while True:
                attempt_opts = (
                    opts if attempt == 0 else opts.model_copy(update={"seed": opts.seed + attempt})
                )
                text, result, used_in, used_out, retry_after = self._attempt(
                    msgs, schema, json_schema, attempt_opts
                )
                tokens_in += used_in
                tokens_out += used_out
                if meter is not None:
                    meter.before = tokens_out
                if result.ok:
                    break
                server_failed = result.error_kind in TRANSIENT_KINDS
                throttled += int(server_failed)
                if self.remote and server_failed:
                    if transient >= opts.transient_retries:
                        break
                    wait = backoff_wait(transient, opts, retry_after)
                    if waited + wait > opts.retry_budget_s:
                        result = ParseResult(
                            None,
                            result.error_kind,
                            f"{result.error} (gave up: the next wait of {wait:.1f}s would pass "
                            f"retry_budget_s={opts.retry_budget_s:g})",
                        )
                        break
                    self._sleep(wait)
                    waited += wait
                    transient += 1
                    continue
                if attempt >= opts.retries:
                    break
                attempt += 1
            if meter is not None:
                meter.settle(tokens_out)
        record = LLMCall(
            backend=self.name,
            model=self.model,
            messages=[m.model_dump() for m in msgs],
            schema_name=schema.__name__ if schema is not None else None,
            raw=text,
            parsed=result.value.model_dump(mode="json") if result.value is not None else None,
            error=result.error,
            error_kind=result.error_kind,
            input_tokens=tokens_in,
            output_tokens=tokens_out,
            latency_s=time.perf_counter() - started,
            retries=attempt + transient,
            server=self.server,
            wait_s=waited,
            throttled=throttled,
            sampling=self._sampling(attempt_opts),
        )
        return Reply(value=result.value, text=text, record=record)

    def _model_schema(self, schema: type[BaseModel] | None) -> dict[str, Any] | None:
        """The JSON schema handed to the model, computed once per response class (pydantic takes
        milliseconds per schema; a planner asks with the same class every turn)."""
        if schema is None:
            return None
        key = (self.bound_schemas, self.max_string, self.max_items)
        per_class = _SCHEMAS.setdefault(schema, {})
        if key not in per_class:
            per_class[key] = (
                bounded_json_schema(schema, self.max_string, self.max_items)
                if self.bound_schemas
                else schema.model_json_schema()
            )
        return per_class[key]

    def _attempt(
        self,
        msgs: list[ChatMessage],
        schema: type[BaseModel] | None,
        json_schema: dict[str, Any] | None,
        opts: CallOptions,
    ) -> tuple[str, ParseResult, int, int, float | None]:
        """One generation plus its parse; every failure short of :class:`BackendError` is caught.
        The last element is the server's ``Retry-After`` (seconds), if it sent one."""
        try:
            gen = self._generate(msgs, json_schema, opts)
        except BackendError:
            raise
        except GenerationError as err:
            failure = ParseResult(None, err.kind, storable(str(err) or err.kind))
            text = _kept(err.text if isinstance(err.text, str) else str(err.text))
            return text, failure, err.input_tokens, err.output_tokens, err.retry_after
        except TimeoutError as err:
            return "", ParseResult(None, "timeout", str(err) or "the call timed out"), 0, 0, None
        except Exception as err:  # a model/library failure must not crash the agent
            reason = storable(f"{type(err).__name__}: {err}"[:400])
            return "", ParseResult(None, "backend_error", reason), 0, 0, None
        text = storable(gen.text if isinstance(gen.text, str) else str(gen.text))
        if schema is not None:
            result = parse_reply(text, schema, opts.strict_json, truncated=gen.stopped != "stop")
        elif not text.strip():
            result = ParseResult(None, "empty", "the model returned an empty reply")
        elif len(text) > MAX_REPLY_CHARS:
            result = ParseResult(None, "too_long", f"reply of {len(text)} characters is too long")
        else:
            result = ParseResult(None)
        return _kept(text), result, gen.input_tokens, gen.output_tokens, None

    def _sleep(self, seconds: float) -> None:
        """Wait between attempts (a hook, so a backend may wait differently)."""
        time.sleep(seconds)

    @abstractmethod
    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        """Produce one reply. Constrain decoding to ``json_schema`` when the backend can.

        Raise :class:`BackendUnavailable` when the backend cannot work at all,
        :class:`GenerationError` (or ``TimeoutError``) for a failed call; anything else raised is
        recorded as ``backend_error``.
        """

    def _identity(self) -> dict[str, Any]:
        """Settings beyond ``name``/``model`` that change replies (part of the replay-cache key)."""
        return {}

    def _sampling(self, options: CallOptions) -> dict[str, Any]:
        """The sampling settings this backend sends the model for ``options`` (recorded as
        ``LLMCall.sampling``). The default is the three that llama.cpp and Ollama receive;
        a backend that sends fewer, or none, says so by overriding this."""
        sent: dict[str, Any] = {"temperature": options.temperature, "seed": options.seed}
        if options.max_tokens is not None:
            sent["max_tokens"] = options.max_tokens
        return sent

    def __repr__(self) -> str:
        return f"{type(self).__name__}(model={self.model!r})"
