"""``escagent curriculum``: one memory carried across a sequence of levels.

The evolving-NLWM experiment in one command: the agent plays each level in turn with the same
memory, so lvl_3 starts with what lvl_1 verified, lvl_9 with what lvl_1 and lvl_3 verified, and so
on. A table shows, per level, the outcome, the rules verified there and the world model's precision
and recall against that level's gold rules, and how well it predicts the steps of random-action
traces of that level and (``--score-levels``) of held-out levels (:mod:`escagent.memory.predict`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from escagent.cli.grammar import command_class, format_option

DEFAULT_CURRICULUM = ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"]


def register(app: typer.Typer) -> None:
    app.command(
        "curriculum",
        cls=command_class("--levels", "--json", "--env-steps"),
        context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
    )(curriculum)


def curriculum(
    ctx: typer.Context,
    agent: str = typer.Option("discovery", "--agent", "-a", help="discovery or explorer."),
    levels: list[str] = typer.Option(
        DEFAULT_CURRICULUM, "--level", "-l", help="The levels in order (repeat the option)."
    ),
    memory_db: Path | None = typer.Option(
        None,
        help="The SQLite memory file; 'global' for the user's shared memory; ':memory:' for a "
        "private in-memory one, carried across the levels of this command and lost at exit "
        "(default: $ESCAGENT_MEMORY_DB if set, else that private one).",
    ),
    memory: str = typer.Option("curriculum", help="The named memory carried across levels."),
    seed: int = typer.Option(0, help="Reset seed of every level."),
    backend: str | None = typer.Option(None, help="LLM backend (discovery agent only)."),
    model: str | None = typer.Option(None, help="Model for the backend."),
    backend_opt: list[str] = typer.Option(
        [], "--backend-opt", help="Backend setting KEY=VALUE (YAML value), repeatable."
    ),
    max_steps: int | None = typer.Option(
        None, min=1, help="The most environment steps per level (as `escagent run --max-steps`)."
    ),
    fmt: str = format_option("table", ("table", "json"), "table or json (a list of episodes)"),
    score_levels: list[str] = typer.Option(
        [],
        "--score-levels",
        help="Held-out levels or sets (generated:test-crate_button) on which to score the world "
        "model's predictions after every level (repeatable).",
    ),
    quiet: bool = typer.Option(
        False,
        "--quiet",
        "-q",
        help="No spinner during model calls (never shown when stderr is not a terminal).",
    ),
) -> None:
    """Play LEVELS in order with AGENT, carrying one memory; any other option is the agent's."""
    import json

    from rich.console import Console
    from rich.table import Table

    from escagent.backends import BackendError
    from escagent.backends.watch import watching_calls

    from .live import call_spinner
    from .run import (
        OptionError,
        agent_factory,
        command_flags,
        common_options,
        parse_agent_args,
        parse_backend_opts,
        summary,
    )

    try:
        factory = agent_factory(agent)
        options = parse_agent_args(agent, factory, list(ctx.args), command_flags(ctx))
        options.update(
            common_options(
                agent,
                factory,
                {
                    "--backend": backend,
                    "--model": model,
                    "--backend-opt": parse_backend_opts(backend_opt),
                    "--max-steps": max_steps,
                },
            )
        )
        options.update(memory_db=str(memory_db) if memory_db else None, memory=memory)
        instance = factory(**options)
        records = []
        for level in levels:
            where = getattr(instance, "memory_location", f"memory {memory!r}")
            typer.echo(f"{agent} on {level}; {where}", err=True)
            with watching_calls(call_spinner(quiet)):
                records.append(instance.run(level, seed=seed))
    except BackendError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    except (OptionError, ValueError, OSError, TypeError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    try:
        held_out = _held_out(score_levels)
    except ValueError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    _add_predictions(records, held_out)
    if fmt == "json":
        out = []
        for r in records:
            item = summary(r, None)
            for key in ("world_model_prediction", "world_model_prediction_held_out"):
                if key in r.extra:
                    item[key] = r.extra[key]
            out.append(item)
        typer.echo(json.dumps(out))
        return
    table = Table(title=f"curriculum of {agent}, memory {memory!r}")
    columns = ["level", "goal", "steps", "LLM calls", "verified here", "precision", "recall"]
    columns.append("predicts (level)")
    if held_out:
        columns.append("predicts (held-out)")
    for column in columns:
        table.add_column(column)
    for r in records:
        result = r.memory_result
        precision = result.world_model_precision if result else None
        table.add_row(
            r.level,
            "yes" if r.completed else "no",
            str(r.steps),
            str(r.llm_calls),
            ", ".join(r.discoveries or []) or "-",
            "n/a" if precision is None else f"{precision:.2f}",
            f"{result.world_model_recall if result else 0.0:.2f}",
            *(
                _predicted(r.extra.get(key))
                for key in ("world_model_prediction", "world_model_prediction_held_out")[
                    : 2 if held_out else 1
                ]
            ),
        )
    console = Console()
    console.print(table)
    last = records[-1].memory_result if records else None
    if last is not None:
        console.print("[bold]world model at the end:[/]")
        console.print(last.world_model or "(empty)", markup=False)


def _held_out(refs: list[str]) -> list[str]:
    """The held-out levels (sets expanded), each checked to load."""
    from escagent.levels import load_level
    from escagent.levels.generated import expand_levels

    levels = expand_levels(refs)
    for level in levels:
        load_level(level)
    return levels


def _add_predictions(records: list[Any], held_out: list[str]) -> None:
    """Score each episode's final world model as a next-step predictor."""
    from escagent.memory.predict import prediction_summary

    for r in records:
        result = r.memory_result
        if result is None:
            continue
        rules = result.world_model_rules
        r.extra["world_model_prediction"] = prediction_summary(rules, [r.level])
        if held_out:
            r.extra["world_model_prediction_held_out"] = prediction_summary(rules, held_out)


def _predicted(summary: dict[str, Any] | None) -> str:
    if not summary or summary.get("interaction_accuracy") is None:
        return "-"
    return f"{summary['interaction_accuracy']:.0%} ({summary['unknown_fraction']:.0%} unknown)"
