"""Backends by name: the built-ins, plus third-party ones from ``escagent.backends`` entry points.

Config files and the CLI name a backend (``llamacpp``, ``ollama``, ``langchain``, ``scripted``, or
whatever an installed plugin registers) and pass keyword options; :func:`make_backend` builds it.
The built-ins live in :data:`BUILTIN_BACKENDS` as import paths, imported only when built, so that
listing backends never loads an LLM SDK, and they work without reinstalling the package.

A third-party package plugs in without touching escagent by declaring, in its ``pyproject.toml``::

    [project.entry-points."escagent.backends"]
    mybackend = "my_package.backend:MyBackend"

where ``MyBackend(**options)`` returns an :class:`~escagent.backends.base.Backend`. It may offer an
``availability(**options) -> (usable, reason)`` callable (as an attribute of the factory, or at
module level) that ``escagent backends list`` uses to say whether it works here.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from typing import Any

from escagent.importpath import ImportPathError, import_object, split_path

from .base import Backend

ENTRY_POINT_GROUP = "escagent.backends"
DEFAULT_BACKEND = "llamacpp"

#: name -> "module:factory" for the backends that ship with escagent.
BUILTIN_BACKENDS: dict[str, str] = {
    "llamacpp": "escagent.backends.llamacpp:LlamaCppBackend",
    "ollama": "escagent.backends.ollama:OllamaBackend",
    "langchain": "escagent.backends.langchain:LangChainBackend",
    "openai": "escagent.backends.openai_compat:OpenAICompatBackend",
    "scripted": "escagent.backends.scripted:ScriptedBackend",
    "random": "escagent.backends.random_choice:RandomChoiceBackend",
    "transformers": "escagent.backends.transformers_hf:TransformersBackend",
    "cached": "escagent.backends.cache:cached",
}


@dataclass(frozen=True)
class BackendInfo:
    """Where a backend name comes from."""

    name: str
    target: str
    source: str  # "built-in" | "entry point"
    distribution: str | None = None

    @property
    def origin(self) -> str:
        if self.source == "built-in":
            return "built-in"
        return f"entry point ({self.distribution or 'unknown distribution'})"


def discover() -> dict[str, BackendInfo]:
    """Every backend name available here. A plugin cannot replace a built-in of the same name."""
    found = {
        name: BackendInfo(name, target, "built-in", "escagent")
        for name, target in BUILTIN_BACKENDS.items()
    }
    for entry in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if entry.name in found:
            continue
        dist = getattr(entry, "dist", None)
        dist_name = dist.metadata["Name"] if dist is not None else None
        found[entry.name] = BackendInfo(entry.name, entry.value, "entry point", dist_name)
    return found


def _resolve(target: str) -> tuple[Any, Any]:
    """(module, object) of a backend's import path (:class:`ImportPathError` if it fails)."""
    obj = import_object(target, require_attr=False)
    return import_object(split_path(target)[0], require_attr=False), obj


def _info(name: str) -> BackendInfo:
    known = discover()
    try:
        return known[name]
    except KeyError:
        raise ValueError(
            f"unknown backend {name!r}; known backends: {', '.join(sorted(known))} "
            f"(plugins register under the entry-point group {ENTRY_POINT_GROUP!r})"
        ) from None


def make_backend(name: str = DEFAULT_BACKEND, **options: Any) -> Backend:
    """Build the backend registered as ``name`` with its keyword ``options``.

    Raises ``ValueError`` for an unknown name, and whatever the backend raises for bad options
    (:class:`~escagent.backends.base.BackendUnavailable` when it cannot work here).
    """
    info = _info(name)
    _, factory = _resolve(info.target)
    try:
        backend = factory(**options)
    except TypeError as err:  # an option the backend does not take, or a missing one
        raise ValueError(
            f"backend {name!r}: {err} (see `escagent backends list` for its options)"
        ) from None
    if not isinstance(backend, Backend):
        raise TypeError(
            f"backend {name!r} ({info.target}) built a {type(backend).__name__}, not a Backend"
        )
    return backend


def check_backend(name: str, **options: Any) -> tuple[bool, str]:
    """``(usable, reason)``: can ``name`` work here with these options? Quick, never raises."""
    try:
        info = _info(name)
    except ValueError as err:
        return False, str(err)
    try:
        module, factory = _resolve(info.target)
    except ImportPathError as err:
        return False, str(err)
    except Exception as err:  # a broken plugin must not break the listing
        return False, f"cannot import {info.target}: {type(err).__name__}: {err}"
    check = getattr(factory, "availability", None) or getattr(module, "availability", None)
    if check is None:
        return True, f"{info.target} importable (it offers no availability check)"
    try:
        usable, reason = check(**options)
    except Exception as err:
        return False, f"availability check failed: {type(err).__name__}: {err}"
    return bool(usable), str(reason)
