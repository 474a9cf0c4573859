"""``single-shot``: the thesis' Solver, the baseline every other agent is compared with.

One episode is one model call: build the thesis prompt for the condition (NLWM none/gold, prompt
base/cot, encoding matrix/text) from the initial state, ask for ``{plan, actionSeq}`` (UDLR codes),
convert the codes to turn/forward actions with the thesis' rule and execute them until the goal or
the end of the list. There is no feedback from the environment.

Differences from the thesis, all recorded in the episode record:

* the action list is capped at the episode's step budget (the thesis executed whatever came back:
  one recorded run took 19361 steps); cut codes/actions are listed in ``TurnRecord.invalid``;
* on a backend whose decoding follows the JSON schema as a grammar (the embedded model,
  ``backend.bound_schemas``), the schema is bounded (``maxLength`` on ``plan``, ``maxItems`` on
  ``actionSeq``, items in 0..3) so that a small model stops; the prompt text is the thesis' exactly;
* with the thesis' own schema, codes outside 0..3 pass validation; they are skipped and listed.

A reply that fails validation (empty, not JSON, wrong shape, truncated, timeout, backend error)
becomes an empty plan, as in the thesis: no action is executed, and the reason is in
``TurnRecord.invalid``, the call record's ``error``/``error_kind`` and ``extra["invalid_reply"]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import BaseModel

from escagent.actor import play
from escagent.backends import DEFAULT_BACKEND, Backend, CallOptions
from escagent.episode import Episode, Played
from escagent.thesis import actions as udlr
from escagent.thesis import prompting
from escagent.types import TurnRecord

from .base import EpisodeAgent
from .llm_common import LazyBackend
from .memory_place import nlwm_source

#: Bounds of the schema on grammar-constrained backends (characters of plan, codes in actionSeq).
DEFAULT_PLAN_CHARS = 160
DEFAULT_MAX_ACTIONS = 40
#: Reasons listed in ``TurnRecord.invalid`` are clipped to this length.
_MAX_REASON = 300

SchemaChoice = Literal["auto", "thesis", "bounded"]


def default_max_tokens(plan_chars: int, max_actions: int) -> int:
    """A token budget that fits a bounded reply even at one token per plan character."""
    return plan_chars + 3 * max_actions + 40


class SingleShotAgent(EpisodeAgent):
    """The thesis' single-shot baseline.

    Args:
        nlwm: ``"none"``, ``"gold"`` (the thesis' statements for the level) or your own
            colour -> statement mapping (rendered with the NLWM template).
        prompt: ``"base"`` (zero-shot) or ``"cot"`` (one worked example).
        encoding: ``"matrix"`` or ``"text"``, the thesis' observation encodings.
        backend: a backend name (built with ``escagent.backends.make_backend``) or a
            :class:`~escagent.backends.Backend` instance. Default: the embedded model.
        model: the model for a named backend (Ollama tag, GGUF path, ...); backend default if None.
        backend_options: further keyword arguments for ``make_backend``.
        temperature: sampling temperature of the call.
        max_tokens: generation limit; None: enough for the bounded reply on grammar-constrained
            backends, else the backend's default.
        timeout_s: time limit of the call (None: none).
        retries: further attempts after a failed reply; 0 by default, as the thesis made one call.
        call_options: a full :class:`~escagent.backends.CallOptions` (overrides the four above;
            its ``seed`` is replaced by the episode seed when ``run`` gets one).
        schema: ``"auto"`` (bounded on grammar-constrained backends, else the thesis'),
            ``"thesis"`` or ``"bounded"``.
        plan_chars: ``maxLength`` of ``plan`` in the bounded schema.
        max_actions: ``maxItems`` of ``actionSeq`` in the bounded schema (at most the step budget).
        max_steps: the episode's step budget (default: the level's, 1000 for the thesis').
        random_goal: draw the goal of ``*_rand`` levels at reset.
    """

    name = "single-shot"

    def __init__(
        self,
        nlwm: str | Mapping[str, str] = "none",
        prompt: Literal["base", "cot"] = "base",
        encoding: Literal["matrix", "text"] = "matrix",
        backend: str | Backend = DEFAULT_BACKEND,
        model: str | None = None,
        backend_options: Mapping[str, Any] | None = None,
        temperature: float = 0.0,
        max_tokens: int | None = None,
        timeout_s: float | None = 300.0,
        retries: int = 0,
        call_options: CallOptions | None = None,
        schema: SchemaChoice = "auto",
        plan_chars: int = DEFAULT_PLAN_CHARS,
        max_actions: int = DEFAULT_MAX_ACTIONS,
        max_steps: int | None = None,
        random_goal: bool = True,
    ) -> None:
        if isinstance(nlwm, str) and not prompting.is_nlwm_choice(nlwm):
            raise ValueError(f"nlwm must be none, gold, memory:NAME or a mapping, got {nlwm!r}")
        if prompt not in prompting.PROMPT_CHOICES:
            raise ValueError(f"prompt must be base or cot, got {prompt!r}")
        if encoding not in prompting.ENCODING_CHOICES:
            raise ValueError(f"encoding must be matrix or text, got {encoding!r}")
        if schema not in ("auto", "thesis", "bounded"):
            raise ValueError(f"schema must be auto, thesis or bounded, got {schema!r}")
        if plan_chars < 1 or max_actions < 1:
            raise ValueError("plan_chars and max_actions must be at least 1")
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.nlwm = nlwm
        self.prompt = prompt
        self.encoding = encoding
        self._backend = LazyBackend(backend, model, backend_options)
        self.call_options = call_options or CallOptions(
            temperature=temperature, max_tokens=max_tokens, timeout_s=timeout_s, retries=retries
        )
        self.schema = schema
        self.plan_chars = plan_chars
        self.max_actions = max_actions
        self.max_steps = max_steps
        self.random_goal = random_goal

    # ------------------------------------------------------------------ setup
    @property
    def memory_location(self) -> str | None:
        """Where a ``memory:`` world model is read from (the CLI prints it), else None."""
        return nlwm_source(self.nlwm)

    @property
    def backend(self) -> Backend:
        """The backend, built on first use (so listing or configuring an agent loads no model)."""
        return self._backend.get()

    def response_model(self, budget: int) -> type[BaseModel]:
        """The pydantic model the reply must satisfy for this backend and step budget."""
        bounded = self.schema == "bounded" or (self.schema == "auto" and self.backend.bound_schemas)
        if not bounded:
            return prompting.ActionPlan
        return prompting.bounded_action_plan(self.plan_chars, min(self.max_actions, budget))

    def options_for(self, seed: int | None, schema: type[BaseModel]) -> CallOptions:
        """Call options for one episode: the episode seed, and a token budget that fits the
        bounded reply when none was set."""
        update: dict[str, Any] = {}
        if seed is not None:
            update["seed"] = seed
        if self.call_options.max_tokens is None and schema is not prompting.ActionPlan:
            limit = schema.model_json_schema()["properties"]["actionSeq"]["maxItems"]
            update["max_tokens"] = default_max_tokens(self.plan_chars, int(limit))
        return self.call_options.model_copy(update=update) if update else self.call_options

    # ------------------------------------------------------------------ episode
    def play(self, episode: Episode) -> Played:
        """One call, then the converted action list without feedback."""
        env = episode.env
        level_name = env.level.name
        budget = int(env.max_steps)
        messages = prompting.build_messages(env, level_name, self.nlwm, self.prompt, self.encoding)
        schema = self.response_model(budget)
        options = self.options_for(episode.seed, schema)
        reply = self.backend.complete(messages, schema, options)
        call = reply.record  # storable: the backend boundary replaced lone surrogates

        invalid: list[str] = []
        if reply.value is None:
            plan, requested = "", []
            reason = f"reply rejected ({call.error_kind}): {call.error}"
            invalid.append(_clip(reason + "; the thesis treats this as an empty plan"))
        else:
            plan = str(getattr(reply.value, "plan", ""))
            requested = list(getattr(reply.value, "actionSeq", []))
        codes = _valid_codes(requested, budget, invalid)
        planned = udlr.udlr_to_lrf(codes, env.agent_dir)
        cut = len(codes) < sum(1 for c in requested if udlr.is_udlr(c)) or len(planned) > budget
        if len(planned) > budget:
            invalid.append(
                f"{len(planned)} converted actions exceed the step budget of {budget}; "
                f"the last {len(planned) - budget} were cut"
            )
            planned = planned[:budget]

        outcome = play(env, planned)
        executed, completed = outcome.actions, outcome.terminated
        events = list(outcome.events)
        stopped = _stopped_early(reply.value is None, completed, cut, len(executed) < len(planned))

        episode.add_turn(
            TurnRecord(
                index=0,
                call=call,
                reasoning=plan,
                requested=requested,
                actions=executed,
                events=events,
                invalid=invalid,
                stopped_early=stopped,
            )
        )
        return Played(
            completed=completed,
            actions=executed,
            plan=plan,
            budgets={
                "max_steps": budget,
                "max_tokens": options.max_tokens,
                "max_actions": _max_items(schema),
                "plan_chars": _max_length(schema),
            },
            config=self._config(schema, options),
            extra={
                "udlr": codes,
                "planned_actions": len(planned),
                "llm_latency_s": call.latency_s,
                "invalid_reply": call.error_kind if reply.value is None else None,
            },
        )

    def _config(self, schema: type[BaseModel], options: CallOptions) -> dict[str, Any]:
        backend = self.backend
        return {
            "nlwm": self.nlwm if isinstance(self.nlwm, str) else dict(self.nlwm),
            "prompt": self.prompt,
            "encoding": self.encoding,
            "backend": backend.name,
            "model": backend.model,
            "schema": "thesis" if schema is prompting.ActionPlan else "bounded",
            "call_options": options.model_dump(mode="json"),
            "random_goal": self.random_goal,
        }


def _clip(text: str) -> str:
    return text if len(text) <= _MAX_REASON else text[: _MAX_REASON - 3] + "..."


def _valid_codes(requested: list[Any], budget: int, invalid: list[str]) -> list[int]:
    """The UDLR codes to convert: codes outside 0..3 skipped, the list capped at the budget (each
    code costs at least one step). Every rejection is appended to ``invalid``."""
    codes: list[int] = []
    bad: list[str] = []
    for index, code in enumerate(requested):
        if udlr.is_udlr(code):
            codes.append(int(code))
        else:
            bad.append(f"{_short(code)} at {index}")
    if bad:
        shown = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
        invalid.append(_clip(f"{len(bad)} action code(s) outside 0..3 skipped: {shown}"))
    if len(codes) > budget:
        invalid.append(
            f"{len(codes)} action codes exceed the step budget of {budget}; "
            f"the last {len(codes) - budget} were cut"
        )
        codes = codes[:budget]
    return codes


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 24 else text[:21] + "..."


def _stopped_early(rejected: bool, completed: bool, cut: bool, unfinished: bool) -> str | None:
    """Why the turn did not run the model's whole action list (None: it did)."""
    if rejected:
        return "invalid_reply"
    if completed:
        return "goal" if unfinished or cut else None
    if cut or unfinished:
        return "step_budget"
    return None


def _max_items(schema: type[BaseModel]) -> int | None:
    value = schema.model_json_schema()["properties"]["actionSeq"].get("maxItems")
    return int(value) if value is not None else None


def _max_length(schema: type[BaseModel]) -> int | None:
    value = schema.model_json_schema()["properties"]["plan"].get("maxLength")
    return int(value) if value is not None else None
