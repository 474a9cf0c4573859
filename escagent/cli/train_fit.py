"""``escagent train fit``: LoRA fine-tuning of the packaged Gemma 3 270M on expert decisions
(see :mod:`escagent.train.fit`; the optional extra ``train``)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from escagent.cli.grammar import command_class


def register(app: typer.Typer) -> None:
    from .train import train_app

    train_app.command("fit")(fit)
    train_app.command("ship", cls=command_class("--to"))(ship)


def fit(
    data_file: Path = typer.Option(..., "--data", "-d", help="A file of escagent train data."),
    out: Path = typer.Option(..., "--out", "-o", help="Run folder (resumed if it holds one)."),
    steps: int = typer.Option(60, "--steps", min=1, help="Optimiser steps."),
    batch: int = typer.Option(2, "--batch", min=1, help="Examples per step."),
    grouping: str = typer.Option(
        "length",
        "--grouping",
        help="How examples share a step: length (similar lengths, least padding) or mixed (a "
        "fresh shuffle each epoch, so one episode's alike decisions do not fill a batch).",
    ),
    loss: str = typer.Option(
        "reply",
        "--loss",
        help="Tokens that carry the loss: reply (the whole reply) or choice (the chosen "
        "number's digits and the token ending it; several times faster per step, the "
        "reasoning line left to the base model).",
    ),
    rank: int = typer.Option(8, "--rank", min=1, help="LoRA rank."),
    alpha: int = typer.Option(16, "--alpha", min=1, help="LoRA alpha."),
    top_layers: int = typer.Option(4, "--top-layers", min=1, help="Top layers with LoRA."),
    lr: float = typer.Option(3e-4, "--lr", min=0.0, help="Learning rate."),
    warmup: int = typer.Option(5, "--warmup", min=0, help="Linear warm-up steps."),
    decay_to: float | None = typer.Option(
        None,
        "--decay-to",
        min=0.0,
        max=1.0,
        help="Cosine fall of the learning rate after the warm-up to lr x DECAY_TO at the last "
        "step (default: constant).",
    ),
    init_from: Path | None = typer.Option(
        None,
        "--init-from",
        help="Start from this peft adapter's LoRA weights (another run's OUT/adapter; same "
        "--rank, --alpha, --top-layers).",
    ),
    input_scaled: bool = typer.Option(
        False,
        "--input-scaled",
        help="Slow each LoRA A column's step by its input feature's size (Gemma's few huge "
        "residual features otherwise dominate every step).",
    ),
    seed: int = typer.Option(0, "--seed", help="Seed (held-out levels, order, init)."),
    heldout: float = typer.Option(0.15, "--heldout", min=0.0, max=0.9, help="Levels held out."),
    eval_examples: int = typer.Option(12, "--eval-examples", min=0, help="Held-out examples."),
    checkpoint_every: int = typer.Option(10, "--checkpoint-every", min=1),
    max_tokens: int = typer.Option(1400, "--max-tokens", min=16, help="Longest example kept."),
    max_examples: int | None = typer.Option(None, "--max-examples", min=1),
    threads: int = typer.Option(2, "--threads", min=1, help="torch threads."),
    conditions: str = typer.Option(
        "", "--conditions", help="Only examples of these data conditions (comma-separated)."
    ),
    choice_weight: float = typer.Option(
        1.0, "--choice-weight", min=0.0, help="Loss weight of the chosen number's tokens."
    ),
    balance: float = typer.Option(
        0.0,
        "--balance",
        min=0.0,
        max=1.0,
        help="Weight examples by (count of their chosen number) ** -BALANCE (1: balanced).",
    ),
    cache: Path | None = typer.Option(
        None, "--cache", help="Folder of the dequantised base model (default: user cache)."
    ),
) -> None:
    """LoRA-tune the packaged Gemma 3 270M on expert decisions (loss on the reply tokens only);
    checkpoints in OUT/checkpoint, the adapter in OUT/adapter, metrics in OUT/metrics.json."""
    from pydantic import ValidationError
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from escagent.train.base_model import TrainUnavailable, load_base, require_train
    from escagent.train.data import DataError, read_data, summary

    try:
        require_train()
        manifest, examples = read_data(data_file)
    except (TrainUnavailable, DataError) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    from escagent.train.examples import FitError
    from escagent.train.fit import FitConfig
    from escagent.train.fit import fit as run_fit

    try:
        config = FitConfig(
            rank=rank,
            alpha=alpha,
            top_layers=top_layers,
            steps=steps,
            batch=batch,
            grouping=grouping,  # type: ignore[arg-type]  # checked by FitConfig
            loss=loss,  # type: ignore[arg-type]  # checked by FitConfig
            lr=lr,
            warmup=warmup,
            decay_to=decay_to,
            init_from=str(init_from) if init_from is not None else None,
            input_scaled=input_scaled,
            seed=seed,
            heldout=heldout,
            eval_examples=eval_examples,
            checkpoint_every=checkpoint_every,
            max_tokens=max_tokens,
            max_examples=max_examples,
            threads=threads,
            choice_weight=choice_weight,
            balance=balance,
            conditions=tuple(c.strip() for c in conditions.split(",") if c.strip()),
        )
    except ValidationError as err:
        typer.echo(f"bad settings: {err}", err=True)
        raise typer.Exit(2) from None
    typer.echo("loading the base model (the first time: minutes, then cached)...", err=True)
    model, tokenizer = load_base(cache=cache)
    info = {"file": str(data_file), "command": manifest.command, **summary(manifest, examples)}
    columns = (
        TextColumn("LoRA steps"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("loss {task.fields[loss]}"),
        TimeElapsedColumn(),
    )
    try:
        with Progress(*columns) as bar:
            task = bar.add_task("fit", total=steps, loss="-")
            metrics = run_fit(
                examples,
                out,
                config,
                model=model,
                tokenizer=tokenizer,
                data_info=info,
                progress=lambda done, total, loss: bar.update(
                    task, completed=done, loss=f"{loss:.3f}" if loss is not None else "-"
                ),
            )
    except FitError as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    shown = metrics.model_dump(exclude={"log", "config", "data"})
    typer.echo(json.dumps({"adapter": str(out / "adapter"), **shown}, indent=2))


def ship(
    run: Path = typer.Argument(..., help="A finished escagent train fit folder."),
    out: Path = typer.Option(..., "--out", "-o", help="Destination folder of the adapter."),
) -> None:
    """Copy a run's adapter (peft files) to a folder with a model card from its metrics."""
    from escagent.train.card import ship as ship_run

    try:
        typer.echo(str(ship_run(run, out)))
    except FileNotFoundError as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
