"""``escagent sweep CONFIG``: run an experiment grid into a resumable SQLite database."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from escagent.cli.grammar import command_class


def register(app: typer.Typer) -> None:
    app.command("sweep", cls=command_class("--db"))(sweep)


def _parse_sets(values: list[str]) -> list[tuple[str, Any]]:
    from escagent.cli.grammar import parse_setting

    out = []
    for item in values:
        try:
            out.append(parse_setting(item, "--set", "seeds.count=2"))
        except ValueError as err:
            typer.echo(str(err), err=True)
            raise typer.Exit(2) from None
    return out


def _list_configs() -> None:
    from rich.console import Console
    from rich.table import Table

    from escagent.experiments import expand, load_config, shipped_configs

    table = Table(title="Shipped experiment configs (escagent sweep NAME)")
    for column in ("name", "episodes", "description"):
        table.add_column(column)
    for name, path in shipped_configs().items():
        try:
            config = load_config(path)
            size, description = str(len(expand(config))), config.description
        except Exception as err:  # a config whose agents have not landed yet still lists
            size, description = "?", f"(not runnable here: {str(err).splitlines()[-1].strip(' -')})"
        table.add_row(name, size, description)
    Console().print(table)


def sweep(
    config_path: str = typer.Argument(
        "", metavar="CONFIG", help="A config file (.yaml/.toml) or a shipped config's name."
    ),
    workers: int | None = typer.Option(
        None,
        "--workers",
        "-w",
        min=1,
        help="Worker processes (default 1); --engine ray: tasks at once (default: the cluster's "
        "CPUs).",
    ),
    dry_run: bool = typer.Option(False, "--dry-run", help="Print the grid and what is done."),
    db: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="Sweep database to write (default runs/<experiment>/episodes.sqlite).",
    ),
    sets: list[str] = typer.Option(
        [], "--set", help="Override a config field, e.g. --set seeds.count=2 (YAML value)."
    ),
    retry_failed: bool = typer.Option(
        False, "--retry-failed", help="Also retry cells that failed max_attempts times."
    ),
    list_configs: bool = typer.Option(False, "--list", help="List the shipped configs."),
    allow_import: bool = typer.Option(
        False,
        "--allow-import",
        help="Accept agents named module:Factory (the sweep imports and calls them: only for "
        "configs you trust).",
    ),
    engine: str = typer.Option(
        "local", "--engine", help="local (worker processes here) or ray (one Ray task per episode)."
    ),
    address: str | None = typer.Option(
        None,
        "--address",
        help="--engine ray: the cluster, auto (the one `ray start` runs here) or HOST:PORT; "
        "default: a Ray instance started for this sweep.",
    ),
    cost_limit: float | None = typer.Option(
        None,
        "--cost-limit",
        min=0.0,
        help="Stop handing out episodes before the experiment's cost (models with a price) "
        "would pass this.",
    ),
) -> None:
    """Run every episode of an experiment grid with N workers, resumable after any interruption.

    Rerun the same command after Ctrl-C, a crash or kill -9: finished episodes are kept, the
    missing ones are run, nothing is duplicated. Failed episodes (backend errors after retries)
    are recorded with their reason and retried on the next run, up to max_attempts in all.
    With --engine ray the episodes run as Ray tasks on a cluster; the database stays here.
    """
    from escagent.experiments import ConfigError, StoreError, default_db, load_config
    from escagent.experiments.runner import ENGINES, EngineUnavailable

    if engine not in ENGINES:
        typer.echo(f"--engine {engine!r}: choose one of {', '.join(ENGINES)}", err=True)
        raise typer.Exit(2)
    if address is not None and engine != "ray":
        typer.echo("--address needs --engine ray (the local engine runs here)", err=True)
        raise typer.Exit(2)

    if list_configs or not config_path:
        if not config_path and not list_configs:
            typer.echo("give a CONFIG (file or shipped name); shipped configs:", err=True)
        _list_configs()
        return
    try:
        config = load_config(config_path, _parse_sets(sets), allow_import=allow_import)
    except ConfigError as err:
        typer.echo(f"config error: {err}", err=True)
        raise typer.Exit(2) from None
    db_path = db or default_db(config)
    try:
        if dry_run:
            _dry_run(config, db_path, retry_failed)
            return
        from escagent.cli.paths import PathProblem, output_file

        try:
            output_file(db_path, "--out" if db is not None else "the sweep database (--out)")
        except PathProblem as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(2) from None
        if cost_limit is not None and not any(m.price for m in config.axes.models or []):
            typer.echo(
                "--cost-limit: no model of this config has a price; add "
                "price: {input_per_1k: ..., output_per_1k: ...} to its models entries",
                err=True,
            )
            raise typer.Exit(2)
        from escagent.experiments.lock import sweep_lock

        count = workers if workers is not None else (0 if engine == "ray" else 1)
        options = RunOptions(count, retry_failed, engine, address, cost_limit)
        with sweep_lock(db_path):  # refused before anything is shown if another sweep runs
            code = _run(config, db_path, options, config_path)
    except StoreError as err:
        typer.echo(f"database error: {err}", err=True)
        raise typer.Exit(2) from None
    except EngineUnavailable as err:
        typer.echo(f"engine error: {err}", err=True)
        raise typer.Exit(2) from None
    raise typer.Exit(code)


def _dry_run(config: Any, db_path: Path, retry_failed: bool) -> None:
    from rich.console import Console
    from rich.table import Table

    from escagent.experiments import EpisodeStore, expand, plan

    if db_path.is_file():
        store = EpisodeStore(db_path, create=False)
        the_plan = plan(config, store, retry_failed)
        store.close()
    else:
        from escagent.experiments.grid import units
        from escagent.experiments.runner import SweepPlan

        cells = expand(config)
        the_plan = SweepPlan(cells, set(), units(cells), {}, {})
    cells = the_plan.cells
    open_keys = {c.key for u in the_plan.open_units for c in u}
    table = Table(title=f"{config.name}: {len(cells)} episodes -> {db_path}")
    for column in ("agent", "episodes", "done", "open", "failed before", "given up"):
        table.add_column(column, justify="right" if column != "agent" else "left")
    per = Counter(c.label for c in cells)
    for label in per:
        keys = [c.key for c in cells if c.label == label]
        table.add_row(
            label,
            str(per[label]),
            str(sum(k in the_plan.done for k in keys)),
            str(sum(k in open_keys for k in keys)),
            str(sum(k in the_plan.failures for k in keys)),
            str(sum(k in the_plan.given_up for k in keys)),
        )
    console = Console()
    console.print(table)
    axes = {
        "levels": len(config.levels),
        "seeds": len(config.seed_list),
        **{k: len(v) for k, v in config.axes.model_dump(exclude_none=True).items()},
    }
    console.print(
        "grid: " + " x ".join(f"{n} {k}" for k, n in axes.items()) + " (per agent where"
        " the axis applies)"
    )
    console.print(
        f"done {len(the_plan.done)}/{len(cells)}, to run {the_plan.open_cells}, "
        f"given up {len(the_plan.given_up)} (after {config.max_attempts} failed attempts"
        f"{'; --retry-failed retries them' if the_plan.given_up else ''})"
    )


@dataclass(frozen=True)
class RunOptions:
    """How a sweep runs (the command's options that do not change the grid)."""

    workers: int = 1
    retry_failed: bool = False
    engine: str = "local"
    address: str | None = None
    cost_limit: float | None = None


def _run(config: Any, db_path: Path, options: RunOptions, source: str) -> int:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from escagent.experiments import EpisodeStore, plan, run_sweep
    from escagent.textsafety import markup_safe

    workers, retry_failed = options.workers, options.retry_failed
    console = Console(stderr=True)
    store = EpisodeStore(db_path)
    the_plan = plan(config, store, retry_failed)
    solved_before = store.db.execute(
        "select count(*) from episodes where completed = 1 and experiment = ?", [config.name]
    ).fetchone()[0]
    store.close()
    total = len(the_plan.cells)
    done = len(the_plan.done)
    if not the_plan.open_units:
        console.print(
            f"{config.name}: all {done}/{total} episodes are done"
            + (f" ({len(the_plan.given_up)} given up; --retry-failed)" if the_plan.given_up else "")
            + f" -> {db_path}"
        )
        return 0
    where = (
        f"{min(workers, len(the_plan.open_units))} worker(s)"
        if options.engine == "local"
        else f"Ray ({options.address or 'a private instance'})"
    )
    console.print(
        f"{config.name}: {total} episodes, {done} done, running {the_plan.open_cells} on "
        f"{where} -> {db_path}"
    )
    counts = {"done": done, "solved": int(solved_before), "failed": 0}

    def rate() -> str:
        n = counts["done"]
        share = f"{counts['solved'] / n:.0%}" if n else "-"
        return f"solved {counts['solved']}/{n} ({share}) failed {counts['failed']}"

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(config.name, total=total, completed=done, rate=rate())

        def on_event(kind: str, cell: Any, info: dict[str, Any]) -> None:
            if kind == "done":
                counts["done"] += 1
                counts["solved"] += int(bool(info.get("completed")))
                progress.update(task, advance=1, rate=rate())
            elif kind in ("failed", "worker_died"):
                counts["failed"] += 1
                progress.update(task, rate=rate())
                first = (str(info.get("reason", "")).splitlines() or [""])[0][:160]
                where = cell.describe() if cell is not None else "?"
                text = markup_safe(f"{where}: {info.get('kind')}: {first}")
                progress.console.print(f"[yellow]failed[/] {text}")
            elif kind in ("server_down", "server_up", "all_down"):
                colour = "green" if kind == "server_up" else "red"
                what = kind.replace("_", " ")
                detail = markup_safe(str(info.get("reason") or "")[:200])
                progress.console.print(
                    f"[{colour}]{what}[/] {info.get('model')} {info.get('url') or ''}: {detail}"
                )

        result = run_sweep(
            config,
            db_path,
            workers,
            on_event,
            retry_failed,
            str(source),
            engine=options.engine,
            address=options.address,
            cost_limit=options.cost_limit,
        )
    if result.interrupted:
        console.print(
            f"interrupted: {counts['done']}/{total} done; run the same command again to resume"
        )
        return 130
    if result.aborted:
        console.print(f"[red]stopped[/]: the backend is unavailable: {markup_safe(result.aborted)}")
        return 1
    left = total - counts["done"]
    for server in result.servers:
        state = f"down ({server['down']})" if server["down"] else "up"
        console.print(
            f"server {server['url']} ({server['model']}): {server['episodes']} episode(s), "
            f"{server['throttled']} throttled call(s), {server['moved']} moved away, "
            + markup_safe(state)
        )
    if result.spent is not None:
        solved = counts["solved"]
        per_solved = f", {result.spent / solved:.4f} per solved episode" if solved else ""
        console.print(f"cost so far: {result.spent:.4f}{per_solved}")
    if result.stopped:
        console.print(f"[yellow]stopped before the cost limit[/]: {result.stopped}")
    if result.failed:
        from escagent.experiments.runner import worker_log

        console.print(
            f"failure reasons: the failures table of {db_path}; worker output: "
            f"{worker_log(db_path)}"
        )
    console.print(
        f"{config.name}: {result.finished} episodes in {result.seconds:.1f}s, "
        f"{result.failed} failed attempt(s); {counts['done']}/{total} done"
        + (f", {left} open (rerun to retry)" if left else "")
    )
    return 0 if not left else 1
