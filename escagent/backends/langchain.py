"""``langchain``: any LangChain chat model (``langchain_core`` ``BaseChatModel``) as a backend.

Two ways in:

* wrap a model you built yourself: ``LangChainBackend(ChatOpenAI(model=...))``;
* name it by import path and keyword arguments, so OpenAI-compatible servers (vLLM, the llama.cpp
  server, LM Studio) need no new code::

      LangChainBackend(
          "langchain_openai:ChatOpenAI",
          model_kwargs={"base_url": "http://localhost:8000/v1", "model": "qwen", "api_key": "x"},
      )

Structured replies use the model's own JSON-schema support,
``with_structured_output(schema, method="json_schema", include_raw=True)``; the raw message text
(or the tool-call arguments, for models that implement structured output by tool calling) is then
parsed and validated by :class:`~escagent.backends.base.Backend` like every other backend's text.
Models without structured-output support are asked for plain text and the JSON is read from it
(``structured="text"`` forces that). Prompts are sent unchanged.

Sampling: ``temperature``, ``seed`` and ``max_tokens`` from :class:`CallOptions` are set, per call,
on every one of them the chat model declares as a field (``ChatOpenAI``, ``ChatOllama`` and most
providers declare all three; ``max_tokens`` also as ``num_predict`` or ``max_output_tokens``), so
the model samples as the record says (``pass_options="auto"``, the default). A setting the model
does not declare is not sent, and the call's record (``LLMCall.sampling``) lists only what was
sent. ``pass_options=True`` also sends the undeclared ones as call keyword arguments (for models
that accept anything); ``False`` sends none and records the model's own settings.
``options.extra`` is always passed as call keyword arguments. ``timeout_s`` is enforced around the
call. A watched call (:mod:`.watch`, the CLI's spinner) asks a model that declares ``streaming``
(and ``stream_usage``, so that the token counts stay in the record) to stream, and counts the
tokens LangChain's callbacks report; unwatched calls are made exactly as before.

Unreachable servers, rejected credentials and unknown models raise
:class:`~escagent.backends.base.BackendUnavailable`; other provider errors are recorded per call.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any, Literal

from escagent.importpath import ImportPathError, import_object

from .base import Backend, BackendUnavailable, CallOptions, ChatMessage, Generation, GenerationError
from .deadline import call_within
from .watch import not_streamed, progress_reporter

#: Exception class names (anywhere in the cause chain) meaning "this backend cannot work here".
FATAL_ERROR_NAMES = frozenset(
    {
        "APIConnectionError",
        "ConnectError",
        "AuthenticationError",
        "PermissionDeniedError",
        "NotFoundError",
    }
)
Structured = Literal["auto", "json_schema", "text"]
PassOptions = bool | Literal["auto"]
#: CallOptions setting -> the field names chat models use for it, in order of preference.
SAMPLING_FIELDS: dict[str, tuple[str, ...]] = {
    "temperature": ("temperature",),
    "seed": ("seed",),
    "max_tokens": ("max_tokens", "num_predict", "max_output_tokens"),
}


def load_chat_model(target: str, kwargs: Mapping[str, Any] | None = None) -> Any:
    """Build ``module:ClassName(**kwargs)``; a missing package or bad path -> BackendUnavailable."""
    try:
        factory = import_object(target)
    except ImportPathError as err:
        hint = ""
        if err.missing_module is not None:
            dist = err.missing_module.split(".")[0].replace("_", "-")
            hint = f"; install it: .venv/bin/pip install {dist}"
        raise BackendUnavailable(f"chat model: {err}{hint}") from None
    try:
        chat_model = factory(**dict(kwargs or {}))
    except Exception as err:  # pydantic validation of the provider's settings, missing API key...
        raise BackendUnavailable(
            f"could not build {target} with {dict(kwargs or {})}: {err}"
        ) from None
    _require_chat_model(chat_model, target)
    return chat_model


def _require_chat_model(obj: Any, what: str) -> None:
    from langchain_core.language_models import BaseChatModel

    if not isinstance(obj, BaseChatModel):
        raise BackendUnavailable(f"{what} is a {type(obj).__name__}, not a LangChain BaseChatModel")


def model_label(chat_model: Any) -> str:
    """The model name a chat model reports (``model_name``/``model``), else its class name."""
    for attr in ("model_name", "model", "model_id"):
        value = getattr(chat_model, attr, None)
        if isinstance(value, str) and value:
            return value
    return type(chat_model).__name__


def _to_langchain(messages: list[ChatMessage]) -> list[Any]:
    from langchain_core.messages import AIMessage, HumanMessage, SystemMessage

    kinds = {"system": SystemMessage, "user": HumanMessage, "assistant": AIMessage}
    return [kinds[m.role](content=m.content) for m in messages]


def _is_fatal(err: BaseException) -> bool:
    seen: set[int] = set()
    current: BaseException | None = err
    while current is not None and id(current) not in seen:
        seen.add(id(current))
        if isinstance(current, ConnectionError) or type(current).__name__ in FATAL_ERROR_NAMES:
            return True
        current = current.__cause__ or current.__context__
    return False


def _message_text(message: Any) -> str:
    content = getattr(message, "content", message)
    if isinstance(content, list):  # content blocks
        parts = [b.get("text", "") if isinstance(b, dict) else str(b) for b in content]
        return "".join(parts)
    return content if isinstance(content, str) else str(content)


def _partial_text(err: BaseException) -> str:
    """The text a provider error carries of a reply it refused to parse (openai's
    ``LengthFinishReasonError.completion``), or ''."""
    try:
        content = err.completion.choices[0].message.content  # type: ignore[attr-defined]
    except (AttributeError, IndexError, TypeError):
        return ""
    return content if isinstance(content, str) else ""


#: Fields a chat model may declare that make it stream (and keep usage counts when it does).
STREAMING_FIELDS = ("streaming", "stream_usage")


def _streaming(model: Any) -> Any:
    """A copy of ``model`` that streams, when it declares how; else ``model`` itself."""
    update = {f: True for f in STREAMING_FIELDS if f in type(model).model_fields}
    return model.model_copy(update=update) if "streaming" in update else model


def _token_counter(report: Callable[[int], None]) -> Any:
    """A LangChain callback handler counting streamed tokens into ``report``."""
    from langchain_core.callbacks import BaseCallbackHandler

    class TokenCounter(BaseCallbackHandler):
        tokens = 0

        def on_llm_new_token(self, token: Any, **kwargs: Any) -> None:
            if token:
                self.tokens += 1
                report(self.tokens)

    return TokenCounter()


class LangChainBackend(Backend):
    """A LangChain chat model (an instance, or an import path plus ``model_kwargs``)."""

    name = "langchain"
    streams = True  # when the chat model declares ``streaming``; else it says it does not

    def __init__(
        self,
        chat_model: Any,
        model_kwargs: Mapping[str, Any] | None = None,
        model: str | None = None,
        structured: Structured = "auto",
        pass_options: PassOptions = "auto",
    ) -> None:
        if isinstance(chat_model, str):
            kwargs = dict(model_kwargs or {})
            if model is not None:
                kwargs.setdefault("model", model)
            self.target: str | None = chat_model
            self.chat_model = load_chat_model(chat_model, kwargs)
        else:
            if model_kwargs:
                raise ValueError("model_kwargs only apply when chat_model is an import path")
            _require_chat_model(chat_model, "chat_model")
            self.target = None
            self.chat_model = chat_model
        self.model = model or model_label(self.chat_model)
        self.structured: Structured = structured
        if pass_options not in (True, False, "auto"):
            raise ValueError(f"pass_options must be auto, true or false, got {pass_options!r}")
        self.pass_options: PassOptions = pass_options
        self._text_only_schemas: set[str] = set()

    def _wanted(self, options: CallOptions) -> dict[str, Any]:
        wanted: dict[str, Any] = {"temperature": options.temperature, "seed": options.seed}
        if options.max_tokens:
            wanted["max_tokens"] = options.max_tokens
        return wanted

    def _declared(self, setting: str) -> str | None:
        fields = type(self.chat_model).model_fields
        return next((f for f in SAMPLING_FIELDS[setting] if f in fields), None)

    def _prepared(self, options: CallOptions) -> tuple[Any, dict[str, Any], dict[str, Any]]:
        """The chat model to call (a per-call copy with the sampling fields set), the call's
        keyword arguments, and the sampling settings thereby sent (``setting -> value``)."""
        kwargs: dict[str, Any] = {}
        sent: dict[str, Any] = {}
        model = self.chat_model
        if self.pass_options is False:
            for setting in SAMPLING_FIELDS:
                field = self._declared(setting)
                value = getattr(model, field, None) if field else None
                if value is not None:
                    sent[setting] = value
        else:
            update: dict[str, Any] = {}
            for setting, value in self._wanted(options).items():
                field = self._declared(setting)
                if field is not None:
                    update[field] = value
                    sent[setting] = value
                elif self.pass_options is True:
                    kwargs[setting] = value
                    sent[setting] = value
            if update:
                model = model.model_copy(update=update)
        kwargs.update(options.extra)
        return model, kwargs, sent

    def _sampling(self, options: CallOptions) -> dict[str, Any]:
        return self._prepared(options)[2]

    def _structured_runnable(self, model: Any, json_schema: dict[str, Any]) -> Any | None:
        """``model`` bound to ``json_schema``, or None when it has no structured-output support."""
        key = json.dumps(json_schema, sort_keys=True)
        if self.structured == "text" or key in self._text_only_schemas:
            return None
        try:
            return model.with_structured_output(json_schema, method="json_schema", include_raw=True)
        except (NotImplementedError, ValueError, TypeError):
            if self.structured == "json_schema":
                raise BackendUnavailable(
                    f"{type(self.chat_model).__name__} has no JSON-schema structured output; "
                    "use structured='auto' or 'text'"
                ) from None
            self._text_only_schemas.add(key)
            return None

    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        lc_messages = _to_langchain(messages)
        model, kwargs, _ = self._prepared(options)
        report = progress_reporter()
        config: dict[str, Any] = {}
        if report is not None:
            streaming = _streaming(model)
            if streaming is model:  # no ``streaming`` field: the count comes with the reply
                not_streamed()
            else:
                model = streaming
                config["callbacks"] = [_token_counter(report)]
        runnable = self._structured_runnable(model, json_schema) if json_schema else None
        target = runnable if runnable is not None else model
        try:
            out = call_within(
                lambda: target.invoke(lc_messages, config or None, **kwargs),
                options.timeout_s,
                "the chat model",
            )
        except TimeoutError:
            raise
        except Exception as err:
            if _is_fatal(err):
                raise BackendUnavailable(
                    f"{self.model} via {type(self.chat_model).__name__} cannot be used: "
                    f"{type(err).__name__}: {err} "
                    "(check the server address, API key and model name)"
                ) from None
            if type(err).__name__ == "LengthFinishReasonError":  # openai's structured parse
                raise GenerationError(
                    "truncated",
                    "generation stopped at the token limit before the JSON was complete; "
                    "raise max_tokens or bound the schema",
                    text=_partial_text(err),
                ) from None
            kind = "timeout" if "timeout" in type(err).__name__.lower() else "backend_error"
            raise GenerationError(kind, f"{type(err).__name__}: {err}"[:400]) from None
        if runnable is not None and isinstance(out, dict) and "raw" in out:
            message = out["raw"]
            text = _message_text(message)
            if not text.strip():
                calls = getattr(message, "tool_calls", None) or []
                if calls:
                    text = json.dumps(calls[0].get("args", {}))
                elif isinstance(out.get("parsed"), dict):
                    text = json.dumps(out["parsed"])
        else:
            message = out
            text = _message_text(out)
        usage = getattr(message, "usage_metadata", None) or {}
        meta = getattr(message, "response_metadata", None) or {}
        reason = meta.get("finish_reason") or meta.get("done_reason") or meta.get("stop_reason")
        return Generation(
            text=text,
            input_tokens=int(usage.get("input_tokens", 0) or 0),
            output_tokens=int(usage.get("output_tokens", 0) or 0),
            stopped="length" if reason in ("length", "max_tokens") else "stop",
        )

    def _identity(self) -> dict[str, Any]:
        return {
            "class": f"{type(self.chat_model).__module__}.{type(self.chat_model).__qualname__}",
            "structured": self.structured,
            "pass_options": self.pass_options,
        }


def availability(**kwargs: Any) -> tuple[bool, str]:
    """langchain-core importable, and the named chat model class importable when one is given."""
    import importlib.util

    if importlib.util.find_spec("langchain_core") is None:
        return False, "langchain-core is not installed (.venv/bin/pip install langchain-core)"
    target = kwargs.get("chat_model")
    if isinstance(target, str):
        module_name = target.partition(":")[0]
        try:
            found = importlib.util.find_spec(module_name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            dist = module_name.split(".")[0].replace("_", "-")
            return False, f"{module_name} is not installed (.venv/bin/pip install {dist})"
        return True, f"{target} importable"
    return True, "wraps any langchain_core chat model (pass chat_model=...)"
