"""LLM backends: one interface (``Backend.complete``) over embedded, server and scripted models.

Planners import from here::

    from escagent.backends import CallOptions, ChatMessage, ScriptedBackend, make_backend

See :mod:`escagent.backends.base` for the contract (never raises for a bad reply; raises
:class:`BackendUnavailable` when a backend cannot work here) and :mod:`escagent.backends.registry`
for choosing backends by name. Backend modules with heavy SDKs are imported only when built.
"""

from .base import (
    ERROR_KINDS,
    Backend,
    BackendError,
    BackendUnavailable,
    CallOptions,
    ChatMessage,
    Generation,
    GenerationError,
    Reply,
)
from .cache import CachedBackend, CacheMiss
from .registry import BUILTIN_BACKENDS, DEFAULT_BACKEND, check_backend, discover, make_backend
from .schema import bounded_json_schema, parse_reply
from .scripted import ScriptedBackend, ScriptExhausted

__all__ = [
    "BUILTIN_BACKENDS",
    "DEFAULT_BACKEND",
    "ERROR_KINDS",
    "Backend",
    "BackendError",
    "BackendUnavailable",
    "CacheMiss",
    "CachedBackend",
    "CallOptions",
    "ChatMessage",
    "Generation",
    "GenerationError",
    "Reply",
    "ScriptExhausted",
    "ScriptedBackend",
    "bounded_json_schema",
    "check_backend",
    "discover",
    "make_backend",
    "parse_reply",
]
