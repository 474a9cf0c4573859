"""``escagent run``: play one episode of a level with any registered agent.

Options shared by every agent are declared here (``--agent --level --seed --backend --model
--backend-opt --max-steps --format --png --out --record``, spelt as :mod:`escagent.cli.grammar`
says; the old ``--save``, ``--json`` and ``--env-steps`` still work). Everything else on the
command line is an option of the chosen agent, taken from its factory's keyword parameters:
``--nlwm gold`` becomes
``nlwm="gold"``, ``--plan-chars 80`` becomes ``plan_chars=80`` (converted to the parameter's type),
a bare ``--flag`` / ``--no-flag`` sets a boolean. So a new agent in
:data:`escagent.agents.base.AGENTS` gets a working ``run`` command without touching this module;
``escagent run --agent NAME --agent-options`` lists what it takes.
"""

from __future__ import annotations

import contextlib
import json
import re
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import typer

from escagent.cli.grammar import command_class, format_option, parse_setting
from escagent.textsafety import markup_safe, printable

if typing.TYPE_CHECKING:
    from escagent.types import EpisodeRecord

#: Common options -> the factory parameter they fill (when the agent has it).
COMMON_PARAMETERS: dict[str, str] = {
    "--backend": "backend",
    "--model": "model",
    "--backend-opt": "backend_options",
    "--max-steps": "max_steps",
}
#: A common option that fills another parameter for the agents that take it: ``--max-steps`` is
#: a closed-loop agent's step budget (``env_steps``, which its planner is told), the environment's
#: step limit for every other agent.
PREFERRED_PARAMETERS: dict[str, str] = {"--max-steps": "env_steps"}


def common_parameters(params: Any) -> dict[str, str]:
    """The common options an agent with factory parameters ``params`` takes -> the parameter each
    fills (:data:`COMMON_PARAMETERS`, :data:`PREFERRED_PARAMETERS`)."""
    out: dict[str, str] = {}
    for flag, param in COMMON_PARAMETERS.items():
        preferred = PREFERRED_PARAMETERS.get(flag)
        if preferred is not None and preferred in params:
            out[flag] = preferred
        elif param in params:
            out[flag] = param
    return out


def _own(params: Any) -> list[str]:
    """An agent's own parameters: those no common option fills (nor shadows)."""
    common = set(COMMON_PARAMETERS.values()) | set(common_parameters(params).values())
    return [name for name in params if name not in common]


_NAME = re.compile(r"^--([a-z][a-z0-9-]*)$")


#: What memory agents add to the JSON summary.
def memory_fields(record: EpisodeRecord) -> dict[str, Any]:
    """What a memory agent's record shows of its memory (``--format json`` keys and table rows):
    the rules verified in the episode and the world model's precision and recall; empty for the
    other agents."""
    out: dict[str, Any] = {}
    if record.discoveries is not None:
        out["discoveries"] = record.discoveries
    if record.memory_result is not None:
        out["world_model_precision"] = record.memory_result.world_model_precision
        out["world_model_recall"] = record.memory_result.world_model_recall
    return out


class OptionError(ValueError):
    """An agent option on the command line does not fit the agent."""


class RunCommand(command_class("--save", "--json", "--env-steps")):  # type: ignore[misc]
    """``escagent run``: its help ends with every agent's own options and their descriptions,
    built when the help is shown (so ``escagent --help`` imports no agent)."""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self.epilog = agents_help()
        super().format_help(ctx, formatter)


def register(app: typer.Typer) -> None:
    app.command(
        "run",
        cls=RunCommand,
        context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
    )(run)


def agents_help() -> str:
    """Every registered agent's own options with their descriptions (paragraphs for the help)."""
    from rich.markup import escape

    from escagent.agents.registry import AGENTS, UnknownAgent

    lines = [
        "[bold]Agent options[/bold] (after the common ones; --agent-options lists one agent's):"
    ]
    for agent in sorted(AGENTS):
        try:
            params = _params(agent_factory(agent))
        except (OptionError, UnknownAgent, ImportError):
            continue
        lines.append(f"[bold]--agent {agent}[/bold]")
        for name in _own(params):
            text = escape(params[name].help.replace("``", ""))
            lines.append(f"  --{name.replace('_', '-')}: {text}")
        for flag, name in common_parameters(params).items():
            if name != COMMON_PARAMETERS[flag]:  # a common option with this agent's meaning
                text = escape(params[name].help.replace("``", ""))
                lines.append(f"  {flag}: {text}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- agent options


def agent_factory(name: str) -> Any:
    """The factory registered for agent ``name`` (imported now)."""
    from escagent.agents.registry import UnknownAgent, resolve

    try:
        return resolve(name)
    except UnknownAgent as err:
        raise OptionError(str(err)) from None


def closed_loop(agent: str) -> bool:
    """Whether the agent's episodes are many planner turns (its ``closed_loop`` attribute)."""
    from escagent.agents.registry import closed_loop as is_closed_loop

    return is_closed_loop(agent)


def nearest(word: str, choices: Sequence[str]) -> str | None:
    """The choice closest to a misspelt ``word`` (None when nothing is close)."""
    from escagent.agents.registry import nearest as closest

    return closest(word, choices)


def command_flags(ctx: typer.Context) -> list[str]:
    """The long option names of the running command (typo suggestions)."""
    return [o for p in ctx.command.params for o in getattr(p, "opts", []) if o.startswith("--")]


def _params(factory: Any) -> Any:
    from escagent.agents.registry import parameters

    return parameters(factory).named


def convert(name: str, hint: Any, raw: str) -> Any:
    """Validate a command-line string against a parameter's type hint (pydantic, lax mode)."""
    from pydantic import TypeAdapter, ValidationError

    try:
        adapter: TypeAdapter[Any] = TypeAdapter(hint)
    except Exception:  # a type pydantic cannot check: pass the string through
        return raw
    candidates: list[Any] = [raw]
    if raw[:1] in "{[" or raw in ("null", "true", "false"):
        with contextlib.suppress(ValueError):
            candidates.insert(0, json.loads(raw))
    for candidate in candidates:
        try:
            return adapter.validate_python(candidate)
        except ValidationError as err:
            last = err
    problem = last.errors(include_url=False)[0].get("msg", "invalid value")
    raise OptionError(f"--{name.replace('_', '-')} {raw!r}: {problem}")


def _is_bool(hint: Any) -> bool:
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    return hint is bool or (union and bool in typing.get_args(hint))


def parse_agent_args(
    agent: str, factory: Any, args: list[str], command_options: Sequence[str] = ()
) -> dict[str, Any]:
    """Turn the extra command-line tokens into keyword options of ``factory``. A name that is
    neither an option of the agent nor of the command (``command_options``) is answered with the
    nearest of them ("did you mean --level?")."""
    named = _params(factory)
    params = {n: (p.hint, p.default) for n, p in named.items()}
    own = set(_own(named))
    out: dict[str, Any] = {}
    i = 0
    while i < len(args):
        token = args[i]
        key, eq, inline = token.partition("=")
        match = _NAME.match(key)
        if not match:
            raise OptionError(
                f"unexpected argument {token!r}; agent options look like --name value"
            )
        name = match.group(1).replace("-", "_")
        negated = name.startswith("no_") and name[3:] in params and _is_bool(params[name[3:]][0])
        if negated:
            name = name[3:]
        if name not in own:
            flags = [f"--{n.replace('_', '-')}" for n in params if n in own]
            guess = nearest(key, [*flags, *command_options])
            meant = f"did you mean {guess}? " if guess else ""
            raise OptionError(
                f"agent {agent!r} has no option {key}; {meant}its options: "
                f"{', '.join(flags) or 'none'} (see `escagent run --agent {agent} --agent-options`)"
            )
        hint = params[name][0]
        if negated or (
            _is_bool(hint) and not eq and (i + 1 >= len(args) or args[i + 1][:2] == "--")
        ):
            out[name] = not negated
            i += 1
            continue
        if eq:
            raw = inline
            i += 1
        elif i + 1 < len(args):
            raw = args[i + 1]
            i += 2
        else:
            raise OptionError(f"option {key} of agent {agent!r} needs a value")
        out[name] = convert(name, hint, raw)
    return out


def common_options(agent: str, factory: Any, given: dict[str, Any]) -> dict[str, Any]:
    """The shared options the user gave, as the factory's keyword arguments."""
    taken = common_parameters(_params(factory))
    out: dict[str, Any] = {}
    for flag, value in given.items():
        if value is None or value == {}:
            continue
        if flag not in taken:
            raise OptionError(f"agent {agent!r} does not take {flag}")
        out[taken[flag]] = value
    return out


def parse_backend_opts(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs, the values read as YAML (:func:`~escagent.cli.grammar.parse_setting`:
    numbers, booleans, lists are typed, anything else is a string)."""
    out: dict[str, Any] = {}
    for item in items:
        try:
            key, value = parse_setting(item, "--backend-opt", "n_threads=1")
        except ValueError as err:
            raise OptionError(str(err)) from None
        out[key] = value
    return out


def type_name(hint: Any) -> str:
    """A short readable form of a type hint: ``base|cot``, ``int | None``, ``str``."""
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        return "|".join(str(a) for a in typing.get_args(hint))
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in typing.get_args(hint))
    if hint is type(None):
        return "None"
    if isinstance(hint, type) and origin is None:
        return hint.__name__
    return str(hint).replace("typing.", "").replace("collections.abc.", "")


def describe_options(agent: str, factory: Any) -> str:
    """A plain listing of an agent's own options, for ``--agent-options``."""
    params = _params(factory)
    lines = [f"options of agent {agent!r} (after the common ones, e.g. --level lvl_5):"]
    for name in _own(params):
        param = params[name]
        shown = "required" if param.required else f"default {param.default!r}"
        lines.append(f"  --{name.replace('_', '-')}  ({type_name(param.hint)}; {shown})")
        if param.help:
            lines.append(f"      {param.help}")
    taken = common_parameters(params)
    lines.append(f"common options it takes: {', '.join(taken) or 'none'} (and --level, --seed)")
    for flag, name in taken.items():
        if name != COMMON_PARAMETERS[flag]:
            lines.append(f"  {flag} is this agent's {name}: {params[name].help}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- output


def start_end_png(level: str, record: Any, path: Path) -> Path:
    """Replay the episode's executed actions (the environment is deterministic) and save its
    initial and final states side by side; works for every agent, since every record lists its
    executed actions."""
    from escagent.media import start_end_png as draw

    return draw(record, path, level)


def summary(record: Any, png: Path | None) -> dict[str, Any]:
    """The one JSON object ``--format json`` prints."""
    data = record.model_dump(
        mode="json",
        include={
            "level",
            "agent",
            "seed",
            "completed",
            "steps",
            "actions",
            "plan",
            "llm_calls",
            "input_tokens",
            "output_tokens",
            "seconds",
            "error",
        },
    )
    data["error_kind"] = record.extra.get("error_kind")
    data["invalid"] = [reason for turn in record.turns for reason in turn.invalid]
    data["png"] = str(png) if png is not None else None
    if closed_loop(record.agent):
        data["turns"] = len(record.turns)
        data["budgets"] = {
            "limits": record.budgets,
            "used": {
                "env_steps": record.steps,
                "llm_calls": record.llm_calls,
                "tokens": record.input_tokens + record.output_tokens,
            },
            "stop_reason": record.stop_reason,
        }
    data.update(memory_fields(record))
    return data


def _actions_text(actions: list[int], limit: int = 120) -> str:
    shown = " ".join(str(a) for a in actions[:limit])
    more = f" ... ({len(actions) - limit} more)" if len(actions) > limit else ""
    return f"{shown}{more}" if actions else "(none)"


def print_human(record: Any, png: Path | None) -> None:
    """Plan, actions, rejected parts and the outcome, for people."""
    typer.echo(f"level {record.level}, agent {record.agent}, seed {record.seed}")
    backend = record.config.get("backend")
    if backend:
        typer.echo(f"backend {backend}, model {record.config.get('model')}")
    if record.plan:
        typer.echo(f"plan: {printable(record.plan)}")
    for turn in record.turns if not closed_loop(record.agent) else []:
        if turn.requested:
            typer.echo(f"requested: {printable(_actions_text(list(turn.requested)))}")
        for reason in turn.invalid:
            typer.echo(f"rejected: {printable(reason)}")
    typer.echo(f"actions (0 left, 1 right, 2 forward): {_actions_text(record.actions)}")
    outcome = "goal reached" if record.completed else "goal not reached"
    typer.echo(
        f"outcome: {outcome} after {record.steps} steps; {record.llm_calls} LLM call(s), "
        f"{record.input_tokens} input / {record.output_tokens} output tokens, "
        f"{record.seconds:.1f} s"
    )
    if record.error:
        typer.echo(f"error: {printable(record.error)}")
    if png is not None:
        typer.echo(f"saved {png}")


class LiveTurns:
    """Prints each planner turn as it ends: reasoning, requests, rejections, the reporter's text
    and bars of the steps and calls used so far."""

    def __init__(self, agent: Any, console: Any | None = None) -> None:
        budgets = getattr(agent, "budgets", None)
        self.max_steps = int(getattr(budgets, "env_steps", 0) or 0)
        self.max_calls = int(getattr(budgets, "llm_calls", 0) or 0)
        self.steps = 0
        self.console = console

    def __call__(self, turn: Any) -> None:
        from rich.console import Console

        console = self.console or Console(stderr=False, highlight=False)
        if turn.index == 0:
            self.steps = 0  # a new episode
        self.steps += len(turn.actions)
        calls = turn.index + 1
        console.rule(f"turn {calls}")
        # model text is data: markup escaped, control characters dropped (textsafety)
        if turn.reasoning:
            console.print(f"[bold]reasoning:[/] {markup_safe(_clip(turn.reasoning, 200))}")
        console.print(f"[bold]asked:[/] {markup_safe(_clip(_items_text(turn.requested), 300))}")
        for reason in turn.invalid:
            console.print(f"[red]rejected:[/] {markup_safe(reason)}")
        console.print(f"[bold]executed:[/] {_actions_text(list(turn.actions), 60)}")
        console.print(printable(turn.report), markup=False)
        console.print(
            f"steps {_bar(self.steps, self.max_steps)} {self.steps}/{self.max_steps}   "
            f"calls {_bar(calls, self.max_calls)} {calls}/{self.max_calls}",
            markup=False,
        )


def _bar(used: int, limit: int, width: int = 20) -> str:
    filled = round(width * min(used, limit) / limit) if limit else 0
    return "[" + "#" * filled + "." * (width - filled) + "]"


def _clip(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _items_text(items: list[Any]) -> str:
    from escagent.planning.actions import Skill, describe_item

    out = []
    for item in items:
        out.append(
            describe_item(Skill.model_validate(item)) if isinstance(item, dict) else str(item)
        )
    return ", ".join(out) or "(nothing)"


def print_summary_table(record: Any) -> None:
    """The closed-loop episode at a glance."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{record.agent} on {record.level}", show_header=False)
    table.add_column("what", style="bold")
    table.add_column("value")
    limits = record.budgets
    rows = [
        ("goal reached", "yes" if record.completed else "no"),
        ("stopped because", record.stop_reason or ""),
        ("turns", str(len(record.turns))),
        ("environment steps", f"{record.steps} of {limits.get('env_steps', '?')}"),
        ("LLM calls", f"{record.llm_calls} of {limits.get('llm_calls', '?')}"),
        ("tokens in / out", f"{record.input_tokens} / {record.output_tokens}"),
        ("rejected items", str(sum(len(t.invalid) for t in record.turns))),
        ("seconds", f"{record.seconds:.1f}"),
    ]
    for key, value in memory_fields(record).items():
        text = ", ".join(value) or "none" if isinstance(value, list) else _fmt(value)
        rows.append((key.replace("_", " "), text))
    for what, value in rows:
        table.add_row(what, value)
    Console().print(table)


def _fmt(value: Any) -> str:
    return "n/a" if value is None else f"{value:.2f}" if isinstance(value, float) else str(value)


def print_world_model(record: Any, level: str) -> None:
    """The discovered world model beside the level's gold rules."""
    from rich.console import Console
    from rich.table import Table

    from escagent.memory import gold_rules, parse_rule

    memory = record.memory_result
    memory_rules = {parse_rule(line) for line in memory.world_model_rules}
    table = Table(title=f"world model after this episode vs gold rules of {record.level}")
    table.add_column("gold rule")
    table.add_column("in the world model?")
    for rule in gold_rules(level):
        table.add_row(rule.sentence, "[green]yes[/]" if rule in memory_rules else "[red]no[/]")
    console = Console()
    console.print(table)
    console.print(f"[bold]discovered world model (memory {memory.memory}):[/]")
    console.print(memory.world_model or "(empty)", markup=False)


def check_outputs(
    agent: str,
    level: str,
    record_file: Path | None,
    save: Path | None,
    png: Path | bool | None,
    cache: Path | None,
) -> None:
    """Check every path the run will write before the episode starts (``png`` None: no
    picture; the default picture path is checked too)."""
    from escagent.cli.paths import output_file, output_folder

    if record_file is not None:
        output_file(record_file, "--record")
    if save is not None:
        output_folder(save, "--out")
    if cache is not None:
        output_file(cache, "--cache")
    if png is not False:
        output_file(png if isinstance(png, Path) else default_png(agent, level, save), "--png")


def default_png(agent: str, level: str, save: Path | None) -> Path:
    """Where the run's picture goes without ``--png``: in the ``--out`` folder when there is one
    (a run told where to save writes nothing elsewhere), else in ``out/``."""
    return (save if save is not None else Path("out")) / f"run-{agent}-{Path(level).stem}.png"


def with_cache(
    agent: str, factory: Any, options: dict[str, Any], path: Path, mode: str
) -> dict[str, Any]:
    """Options with the agent's backend built now and wrapped in the record/replay cache."""
    from escagent.backends import DEFAULT_BACKEND, CachedBackend, make_backend

    if "backend" not in _params(factory):
        raise OptionError(f"agent {agent!r} makes no model calls; --cache does not apply")
    out = dict(options)
    kwargs = dict(out.pop("backend_options", None) or {})
    model = out.pop("model", None)
    if model is not None:
        kwargs["model"] = model
    inner = make_backend(str(out.get("backend") or DEFAULT_BACKEND), **kwargs)
    out["backend"] = CachedBackend(inner, path, mode)  # type: ignore[arg-type]
    return out


def write_record(record: Any, path: Path) -> Path:
    """Write the full episode record as JSON (before any picture, so that no picture step can
    lose it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(record.model_dump_json(indent=2), encoding="utf-8")
    return path


def try_picture(what: str, draw: Any) -> Path | None:
    """Draw one picture; a failure is reported as a warning and returns None (the record and the
    summary never depend on a picture)."""
    try:
        return Path(draw())
    except Exception as err:  # a picture must never cost the user the finished episode
        typer.echo(f"warning: could not write the {what} ({type(err).__name__}: {err})", err=True)
        return None


# ----------------------------------------------------------------------------- command


def run(
    ctx: typer.Context,
    agent: str = typer.Option("single-shot", "--agent", "-a", help="Agent name (see AGENTS)."),
    level: str = typer.Option(
        "lvl_1",
        "--level",
        "-l",
        help="Built-in level, .level file, generated:SET/INDEX or generated:MECHANICS@WxH/SEED.",
    ),
    seed: int | None = typer.Option(
        None, min=0, max=2**31 - 1, help="Reset seed (also the model's seed)."
    ),
    backend: str | None = typer.Option(
        None, help="LLM backend: llamacpp (default: embedded Gemma 3 270M), ollama, langchain, ..."
    ),
    model: str | None = typer.Option(None, help="Model for the backend, e.g. qwen2.5:14b."),
    backend_opt: list[str] = typer.Option(
        [], "--backend-opt", help="Backend setting KEY=VALUE, repeatable (e.g. n_threads=1)."
    ),
    max_steps: int | None = typer.Option(
        None,
        min=1,
        help="The most environment steps of the episode: a closed-loop agent's step budget "
        "(its planner is told it; default 300), else the environment's limit (default: the "
        "level's).",
    ),
    fmt: str = format_option("text", ("text", "json"), "text (for people) or json (one object)"),
    png: Path | None = typer.Option(
        None,
        help="Where to save the start and final states side by side (default: "
        "run-AGENT-LEVEL.png in the --out folder, else in out/).",
    ),
    no_png: bool = typer.Option(False, "--no-png", help="Do not save a picture."),
    record_file: Path | None = typer.Option(
        None, "--record", help="Also write the full episode record (every call) as JSON here."
    ),
    save: Path | None = typer.Option(
        None, "--out", "-o", help="Save the episode in this folder: record.json and episode.gif."
    ),
    cache: Path | None = typer.Option(
        None,
        "--cache",
        help="Record/replay model calls in this SQLite file (a re-run with "
        "--cache-mode read makes no model call and reproduces the episode).",
    ),
    cache_mode: str = typer.Option("read-write", help="off | read | write | read-write."),
    agent_options: bool = typer.Option(
        False, "--agent-options", help="List the chosen agent's own options and exit."
    ),
    quiet: bool = typer.Option(
        False,
        "--quiet",
        "-q",
        help="No spinner during model calls (never shown when stderr is not a terminal).",
    ),
) -> None:
    """Play one episode of LEVEL with AGENT and print its plan, actions and outcome.

    Any other option belongs to the agent, e.g. `escagent run --agent single-shot --level lvl_5
    --nlwm gold --prompt cot --encoding text`; `--agent-options` lists them. Without backend
    options the single-shot agent runs on the embedded Gemma 3 270M.
    """
    from escagent.backends import BackendError
    from escagent.backends.watch import watching_calls

    from .live import call_spinner

    as_json = fmt == "json"
    try:
        factory = agent_factory(agent)
        if agent_options:
            typer.echo(describe_options(agent, factory))
            return
        options = parse_agent_args(agent, factory, list(ctx.args), command_flags(ctx))
        given = {
            "--backend": backend,
            "--model": model,
            "--backend-opt": parse_backend_opts(backend_opt),
            "--max-steps": max_steps,
        }
        options.update(common_options(agent, factory, given))
        check_outputs(agent, level, record_file, save, False if no_png else png, cache)
        if cache is not None:
            options = with_cache(agent, factory, options, cache, cache_mode)
        try:
            instance = factory(**options)
        except TypeError as err:  # e.g. a required option missing
            raise OptionError(f"agent {agent!r}: {err}") from None
        looped = bool(getattr(instance, "closed_loop", False))
        live = LiveTurns(instance) if looped and not as_json else None
        if not as_json:
            typer.echo(f"running {agent} on {level} ...", err=True)
        location = getattr(instance, "memory_location", None)
        if location:  # every run says where its memory lives (stderr: JSON keeps stdout clean)
            typer.echo(location, err=True)
        with watching_calls(call_spinner(quiet)):
            record = instance.run(level, seed=seed, observer=live)
    except BackendError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    except (ValueError, OSError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    # The finished episode: its records first, then the pictures, each of which may fail alone.
    saved: list[Path] = []
    failed: list[str] = []
    for target in [record_file, save / "record.json" if save is not None else None]:
        if target is None:
            continue
        try:
            saved.append(write_record(record, target))
        except OSError as err:
            failed.append(f"could not write the record to {target} ({err})")
    picture = None
    if not no_png:
        png_path = png or default_png(agent, level, save)
        picture = try_picture("PNG", lambda: start_end_png(level, record, png_path))
    if save is not None:
        from escagent.media import save_gif

        gif = try_picture("GIF", lambda: save_gif(record, save / "episode.gif", level))
        saved += [gif] if gif is not None else []
    if as_json:
        typer.echo(json.dumps(summary(record, picture)))
    else:
        print_human(record, picture)
        if looped:
            print_summary_table(record)
        if record.memory_result is not None:
            print_world_model(record, level)
        for path in saved:
            typer.echo(f"saved {path}")
    if record.extra.get("error_kind") and not failed:
        if as_json:  # (print_human showed it already)
            typer.echo(f"error: {printable(str(record.error))}", err=True)
        raise typer.Exit(1)  # no model decision at all: not a result
    if failed:
        for message in failed:
            typer.echo(f"error: {message}", err=True)
        typer.echo("the full record follows so that it is not lost:", err=True)
        typer.echo(record.model_dump_json(indent=2), err=as_json)  # JSON: stdout one object
        raise typer.Exit(2)
