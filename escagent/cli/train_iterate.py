"""``escagent train iterate``: expert iteration of the trained planner (see
:mod:`escagent.train.iterate`; the optional extras ``train`` and ``embedded``)."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    from .train import train_app

    train_app.command("iterate")(iterate)


def _fit_settings(path: Path | None, steps: int | None) -> dict[str, object]:
    """FitConfig fields from a JSON file: a run's ``metrics.json`` (its ``config``) or the
    fields themselves; ``steps`` overrides."""
    settings: dict[str, object] = {}
    if path is not None:
        loaded = json.loads(path.read_text(encoding="utf-8"))
        settings = dict(loaded.get("config", loaded)) if isinstance(loaded, dict) else {}
    if steps is not None:
        settings["steps"] = steps
    return settings


def iterate(
    data_file: Path = typer.Option(..., "--data", "-d", help="The base escagent train data."),
    out: Path = typer.Option(..., "--out", "-o", help="Folder of the rounds."),
    adapter: str = typer.Option(
        "planner", "--adapter", help="Adapter of round 0: a shipped name, peft dir or GGUF file."
    ),
    rounds: int = typer.Option(1, "--rounds", min=1, help="Rounds of play and retraining."),
    per_mix: int = typer.Option(1, "--per-mix", min=1, help="Fresh levels per mechanic set."),
    mechanics: str | None = typer.Option(
        None, "--mechanics", help="Mechanic sets separated by ';' (default: the data's eight)."
    ),
    conditions: str = typer.Option(
        "none,gold,discovered", "--conditions", help="Conditions the learner plays under."
    ),
    temperature: float = typer.Option(0.7, "--temperature", min=0.0, help="Learner sampling."),
    llm_calls: int = typer.Option(12, "--llm-calls", min=1, help="Decisions per episode."),
    env_steps: int = typer.Option(300, "--max-steps", min=1, help="Steps per episode."),
    n_threads: int = typer.Option(2, "--n-threads", min=1, help="llama.cpp threads."),
    fit_settings: Path | None = typer.Option(
        None,
        "--fit-settings",
        help="JSON of the retraining's settings: a run's metrics.json or FitConfig fields "
        "(default: escagent train fit's defaults).",
    ),
    steps: int | None = typer.Option(None, "--steps", min=1, help="Override the fit's steps."),
    cache: Path | None = typer.Option(None, "--cache", help="Folder of the dequantised base."),
) -> None:
    """Play fresh training levels with the current adapter (sampling), keep its verified
    successes and the expert's corrections of its failures, retrain; completion per round."""
    from pydantic import ValidationError

    from escagent.train.base_model import TrainUnavailable, load_base, require_train
    from escagent.train.data import DEFAULT_MIXES, DataError, read_data

    try:
        require_train()
        base = read_data(data_file)
    except (TrainUnavailable, DataError) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    from escagent.train.examples import FitError
    from escagent.train.fit import FitConfig
    from escagent.train.iterate import iterate as run_rounds

    try:
        config = FitConfig(**_fit_settings(fit_settings, steps))  # type: ignore[arg-type]
    except (ValidationError, OSError, ValueError) as err:
        typer.echo(f"bad --fit-settings: {err}", err=True)
        raise typer.Exit(2) from None
    model, tokenizer = load_base(cache=cache)
    try:
        reports = run_rounds(
            base,
            out,
            adapter=adapter,
            rounds=rounds,
            fit_config=config,
            model=model,
            tokenizer=tokenizer,
            mixes=[m.strip() for m in mechanics.split(";") if m.strip()]
            if mechanics
            else list(DEFAULT_MIXES),
            per_mix=per_mix,
            conditions=[c.strip() for c in conditions.split(",") if c.strip()],
            temperature=temperature,
            llm_calls=llm_calls,
            env_steps=env_steps,
            n_threads=n_threads,
            progress=lambda text: typer.echo(text, err=True),
        )
    except (FitError, DataError) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps([r.model_dump() for r in reports], indent=2))
