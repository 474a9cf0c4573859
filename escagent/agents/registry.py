"""The agent registry: names to factories, and what options a factory takes.

The CLI (``escagent run``, ``curriculum``), the sweep configs and the tests all resolve agents and
read their options here, so an agent added to :data:`AGENTS` (or named by its ``module:Factory``
import path) gets a ``run`` command, sweep options and ``--agent-options`` help without touching
them. Factories are imported only when resolved, so listing agents never loads an LLM SDK.
"""

from __future__ import annotations

import difflib
import inspect
import re
import typing
from dataclasses import dataclass
from typing import Any

from escagent.importpath import ImportPathError, import_object

#: name -> "module:factory". A factory takes keyword options and returns an agent
#: (:class:`escagent.agents.base.Agent`).
AGENTS: dict[str, str] = {
    "random": "escagent.agents.random_agent:RandomAgent",
    "oracle": "escagent.agents.oracle:OracleAgent",
    "single-shot": "escagent.agents.single_shot:SingleShotAgent",
    "feedback": "escagent.agents.feedback:FeedbackAgent",
    "discovery": "escagent.agents.discovery:DiscoveryAgent",
    "explorer": "escagent.agents.explorer:ExplorerAgent",
    "ppo": "escagent.rl.agent:PPOAgent",
}


class UnknownAgent(ValueError):
    """No agent of that name is registered (the message lists the known ones)."""


def nearest(word: str, choices: typing.Iterable[str]) -> str | None:
    """The choice closest to a misspelt ``word`` (None when nothing is close)."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return close[0] if close else None


def resolve(name: str, *, allow_import: bool = False) -> Any:
    """The factory of a registered agent name, or (only with ``allow_import``: importing a name
    runs its code) of a ``module:Factory`` import path.

    Raises :class:`UnknownAgent` (a ``ValueError``) naming the known agents and the nearest one.
    """
    target = AGENTS.get(name, name if allow_import and ":" in name else None)
    if target is None:
        guess = nearest(name, AGENTS)
        hint = f" (did you mean {guess!r}?)" if guess else ""
        raise UnknownAgent(f"unknown agent {name!r}{hint}; known: {', '.join(sorted(AGENTS))}")
    try:
        return import_object(target)
    except ImportPathError as err:
        raise UnknownAgent(f"agent {name!r}: {err}") from None


@dataclass(frozen=True)
class Parameter:
    """One keyword option of a factory: its type hint, default (``REQUIRED``: none) and the
    description from the factory's docstring."""

    name: str
    hint: Any
    default: Any
    help: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


REQUIRED = inspect.Parameter.empty


@dataclass(frozen=True)
class Parameters:
    """The options a factory names (in signature order), and whether it takes any others."""

    named: dict[str, Parameter]
    open: bool = False

    def accepts(self, option: str) -> bool:
        return self.open or option in self.named

    def __contains__(self, option: object) -> bool:
        return option in self.named


def parameters(factory: Any) -> Parameters:
    """The keyword options of an agent factory (a class or a function).

    A factory with an ``Options`` pydantic model (the closed-loop agents, see
    :mod:`escagent.agents.options`) takes that model's fields, described by their
    ``description``; any other is read from its signature, type hints and Google-style ``Args:``
    docstring (a class's inherited ``Args:`` count too).
    """
    from pydantic import BaseModel

    model = getattr(factory, "Options", None)
    if isinstance(model, type) and issubclass(model, BaseModel):
        return Parameters(
            {
                name: Parameter(
                    name,
                    field.annotation,
                    REQUIRED if field.is_required() else field.get_default(),
                    field.description or "",
                )
                for name, field in model.model_fields.items()
            }
        )
    try:
        params = list(inspect.signature(factory).parameters.values())
    except (TypeError, ValueError):
        return Parameters({}, True)
    target = factory.__init__ if inspect.isclass(factory) else factory
    try:
        hints = typing.get_type_hints(target)
    except Exception:  # unresolvable hints: accept the raw values
        hints = {}
    docs: dict[str, str] = {}
    for owner in reversed(inspect.getmro(factory)) if inspect.isclass(factory) else [factory]:
        docs.update(docstring_args(owner))
    named = {
        p.name: Parameter(p.name, hints.get(p.name, Any), p.default, docs.get(p.name, ""))
        for p in params
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }
    return Parameters(named, any(p.kind is p.VAR_KEYWORD for p in params))


_ARG = re.compile(r"^ {4}([a-z_][a-z0-9_, ]*):\s*(.*)$")


def docstring_args(obj: Any) -> dict[str, str]:
    """Descriptions from an object's own Google-style ``Args:`` section (``Args (beyond ...):``
    counts too); ``a, b: text`` describes both."""
    doc = inspect.getdoc(obj) if obj.__doc__ else ""
    docs: dict[str, str] = {}
    current: list[str] = []
    in_args = False
    for line in (doc or "").splitlines():
        if line.strip().startswith("Args") and line.strip().endswith(":"):
            in_args = True
            continue
        if in_args and line and not line.startswith(" "):
            break
        match = _ARG.match(line) if in_args else None
        if match:
            current = [n.strip() for n in match.group(1).split(",")]
            for name in current:
                docs[name] = match.group(2)
        elif in_args and line.strip():
            for name in current:
                docs[name] += " " + line.strip()
    return docs


def closed_loop(name: str) -> bool:
    """Whether the agent named ``name`` plays many planner turns per episode (its
    ``closed_loop`` attribute; the CLI shows those turns live and summarises the budgets)."""
    try:
        return bool(getattr(resolve(name), "closed_loop", False))
    except UnknownAgent:
        return False
