"""``escagent rl train`` / ``escagent rl eval``: the thesis' PPO baseline (optional extra rl)."""

from __future__ import annotations

from pathlib import Path

import typer

from escagent.cli.grammar import command_class

rl_app = typer.Typer(
    help="The thesis' PPO baseline: train on lvl_1, evaluate on the thesis' levels and the lvl_5 "
    "variants (needs the optional extra 'rl').",
    no_args_is_help=True,
)

#: The thesis evaluated its PPO policy on these levels (100 episodes each).
EVAL_LEVELS = ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"]
VARIANT_LEVELS = ["lvl_5b", "lvl_5c", "lvl_5d", "lvl_5e"]


def register(app: typer.Typer) -> None:
    app.add_typer(rl_app, name="rl")


def _require() -> None:
    from escagent.rl import RLUnavailable, require_rl

    try:
        require_rl()
    except RLUnavailable as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None


@rl_app.command("train", cls=command_class("--levels"))
def train(
    out: Path | None = typer.Option(None, "--out", "-o", help="Policy .zip (default: data dir)."),
    chosen: list[str] = typer.Option(
        ["lvl_1"],
        "--level",
        "-l",
        help="Training level (the thesis: lvl_1). A distribution instead: "
        "generated:MECHANICS@WxH (a fresh train-split level per episode, e.g. "
        "generated:crate_button@12x12), generated:SET (a shipped set), or the option repeated "
        "(levels of one size).",
    ),
    timesteps: int = typer.Option(100_000, min=1000, help="Environment steps to train for."),
    seed: int = typer.Option(0, help="Training seed."),
    n_envs: int = typer.Option(8, "--n-envs", min=1, help="Parallel environments (in-process)."),
    max_steps: int = typer.Option(250, "--max-steps", min=10, help="Steps per training episode."),
    threads: int = typer.Option(1, min=1, help="torch threads."),
) -> None:
    """Train PPO (stable-baselines3, CPU) on one level and save the policy."""
    _require()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from escagent.levels import LevelError, load_level
    from escagent.rl.train import train_ppo

    level = chosen[0]
    one = len(chosen) == 1 and not level.startswith("generated:")
    levels = None if one else ",".join(chosen)
    try:
        if levels is not None:
            from escagent.env.generated import make_distribution

            make_distribution(levels).close()
        else:
            load_level(level)
    except (LevelError, ValueError) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    if levels is not None and out is None:  # never overwrite the lvl_1 policy
        from escagent.rl.train import default_policy_path

        stem = "".join(ch if ch.isalnum() else "_" for ch in levels).strip("_")
        out = default_policy_path().with_name(f"ppo_{stem}.zip")
    columns = (
        TextColumn("PPO on " + (levels or level)),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeElapsedColumn(),
    )
    with Progress(*columns) as progress:
        task = progress.add_task("train", total=timesteps, status="")

        def on_progress(steps: int, episodes: int, success: float | None) -> None:
            shown = "-" if success is None else f"{success:.0%}"
            progress.update(
                task,
                completed=min(steps, timesteps),
                status=f"{episodes} episodes, last 100 solved {shown}",
            )

        result = train_ppo(
            out,
            level=level,
            timesteps=timesteps,
            seed=seed,
            n_envs=n_envs,
            max_steps=max_steps,
            threads=threads,
            on_progress=on_progress,
            levels=levels,
        )
    solved = "-" if result.recent_success is None else f"{result.recent_success:.0%}"
    typer.echo(
        f"trained {result.timesteps} steps ({result.episodes} episodes) in {result.seconds:.0f}s; "
        f"last 100 training episodes solved {solved}\nsaved {result.path}\n"
        f"next: escagent rl eval --policy {result.path}"
    )


@rl_app.command("eval", cls=command_class("--db"))
def evaluate(
    policy: Path | None = typer.Option(None, "--policy", help="Policy .zip (default: data dir)."),
    db: Path = typer.Option(
        Path("runs/ppo-eval/episodes.sqlite"), "--out", "-o", help="Sweep database to write."
    ),
    episodes: int = typer.Option(100, min=1, help="Episodes per level (seeds 0..N-1)."),
    workers: int = typer.Option(1, "--workers", "-w", min=1, help="Worker processes."),
    levels: list[str] = typer.Option(
        [], "--level", "-l", help="Levels, repeatable (default: the thesis' 6 and lvl_5 variants)."
    ),
    deterministic: bool = typer.Option(False, help="Most likely action instead of sampling."),
) -> None:
    """Evaluate a trained policy as agent "ppo" through a sweep (resumable; the episodes land in
    the same records and reports as every other agent) and print it beside the thesis' PPO."""
    _require()
    from escagent.cli.sweep import RunOptions, _run
    from escagent.experiments import ConfigError, parse_config
    from escagent.rl.train import default_policy_path, file_sha256

    path = (policy or default_policy_path()).resolve()
    if not path.is_file():
        typer.echo(f"no policy at {path}; train one first: escagent rl train", err=True)
        raise typer.Exit(2)
    options: dict[str, object] = {"policy": str(path), "policy_sha256": file_sha256(path)}
    if deterministic:
        options["deterministic"] = True
    data = {
        "name": "ppo-eval",
        "description": "PPO trained on lvl_1, evaluated as in the thesis",
        "levels": levels or EVAL_LEVELS + VARIANT_LEVELS,
        "seeds": {"start": 0, "count": episodes},
        "agents": [{"name": "ppo", "options": options}],
    }
    try:
        config = parse_config(data, "escagent rl eval")
    except ConfigError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    code = _run(config, db, RunOptions(workers=workers), "escagent rl eval")
    _print_results(db, config.levels, str(path))
    raise typer.Exit(code)


def _print_results(db: Path, levels: list[str], policy: str) -> None:
    import json

    from rich.console import Console
    from rich.table import Table

    from escagent.experiments import EpisodeStore
    from escagent.experiments.report.anchors import level_anchors

    store = EpisodeStore(db, create=False)
    rows = [
        r
        for r in store.episodes("ppo-eval")
        if json.loads(str(r["options"])).get("policy") == policy
    ]
    store.close()
    table = Table(title=f"PPO (trained on lvl_1) vs the thesis' PPO — {db}")
    for column in (
        "level",
        "n",
        "completion",
        "interaction (thesis rule)",
        "interaction (events)",
        "thesis PPO completion",
        "thesis PPO interaction",
    ):
        table.add_column(column, justify="left" if column == "level" else "right")
    for level in levels:
        mine = [r for r in rows if r["level"] == level]
        if not mine:
            continue
        n = len(mine)
        ppo = level_anchors(level, variants=level in VARIANT_LEVELS).get("thesis PPO")
        table.add_row(
            level,
            str(n),
            f"{sum(int(r['completed']) for r in mine) / n:.0%}",
            f"{sum(int(r['thesis_interacted']) for r in mine) / n:.0%}",
            f"{sum(int(r['interacted']) for r in mine) / n:.0%}",
            ppo.text("completion") if ppo else "",
            ppo.text("interaction") if ppo else "",
        )
    Console().print(table)
