"""``escagent train``: training the embedded planner on verified expert experience.

``train data`` writes expert decisions on generated training levels (:mod:`escagent.train.data`);
``train fit`` (:mod:`escagent.cli.train_fit`) fine-tunes the packaged Gemma 3 270M on them.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import typer

from escagent.cli.grammar import command_class

train_app = typer.Typer(
    help="Train the embedded planner: expert data on generated training levels (train data), "
    "LoRA fine-tuning of the packaged Gemma 3 270M on it (train fit, extra 'train').",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(train_app, name="train")


def _split(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


@train_app.command("data", cls=command_class("--env-steps"))
def data(
    out: Path = typer.Option(..., "--out", "-o", help="The JSONL file to write."),
    mechanics: str | None = typer.Option(
        None,
        "--mechanics",
        help="Mechanic sets separated by ';', each a comma-separated set "
        "(default: the shipped test sets' eight sets; the levels are train-split layouts).",
    ),
    sizes: str = typer.Option("8x8,10x10,12x12", "--sizes", help="Level sizes, used in turn."),
    per_mix: int = typer.Option(4, "--per-mix", min=1, help="Levels per mechanic set."),
    seed: int = typer.Option(0, "--seed", help="Generator seed (everything follows from it)."),
    conditions: str = typer.Option(
        "none,gold,discovered,discovered:oracle",
        "--conditions",
        help="Prompt conditions, each NAME or NAME:EXPERT: none (no world model; explorer), "
        "gold (the level's gold rules; oracle), discovered (the discovery agent's memory; "
        "explorer).",
    ),
    histories: str = typer.Option("1,2,3", "--histories", help="History lengths, used in turn."),
    llm_calls: int = typer.Option(60, "--llm-calls", min=1, help="Decisions per episode at most."),
    env_steps: int = typer.Option(600, "--max-steps", min=1, help="Steps per episode at most."),
    noise: float = typer.Option(
        0.0,
        "--noise",
        min=0.0,
        max=0.99,
        help="Probability that a turn runs a random other menu option instead of the expert's "
        "(the expert's pick is still the recorded reply), so the data shows the expert "
        "recovering from departures like a learner's own; e.g. 0.2.",
    ),
    force: bool = typer.Option(False, "--force", help="Replace an existing --out file."),
) -> None:
    """Run the experts through the closed loop on generated training levels and write each
    decision as the exact planner prompt plus the reply picking the expert's option (episodes
    kept only when they reached the goal with what they relied on verified)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from escagent.levels.generate import GenerateError
    from escagent.train.data import DEFAULT_MIXES, DataError, collect, summary, write_data

    if out.exists() and not force:
        typer.echo(f"{out} exists; pass --force to replace it", err=True)
        raise typer.Exit(2)
    try:
        history_list = [int(h) for h in _split(histories)]
    except ValueError:
        typer.echo(f"--histories {histories!r}: expected numbers such as 1,2,3", err=True)
        raise typer.Exit(2) from None
    columns = (TextColumn("expert episodes"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(*columns, transient=True) as bar:
            task = bar.add_task("episodes", total=None)
            manifest, examples = collect(
                mixes=(
                    [m.strip() for m in mechanics.split(";") if m.strip()]
                    if mechanics
                    else list(DEFAULT_MIXES)
                ),
                sizes=_split(sizes),
                per_mix=per_mix,
                seed=seed,
                conditions=_split(conditions),
                histories=history_list,
                llm_calls=llm_calls,
                env_steps=env_steps,
                noise=noise,
                command=shlex.join(["escagent", *sys.argv[1:]]),
                progress=lambda done, total: bar.update(task, completed=done, total=total),
            )
    except (DataError, GenerateError) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    write_data(out, manifest, examples)
    typer.echo(json.dumps({"out": str(out), **summary(manifest, examples)}, indent=2))
