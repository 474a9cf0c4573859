"""``escagent replay-thesis``: the thesis' tables recomputed from recorded runs, beside its own."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from escagent.cli.grammar import command_class, format_option

_LABELS = {"exp1": "exp1 (without NLWM)", "exp2": "exp2 (with NLWM)"}
_METRICS = ("Interaction", "Completeness", "Total")


def register(app: typer.Typer) -> None:
    app.command("replay-thesis", cls=command_class("--json"))(replay_thesis)


def _rows(ours: dict[str, Any], theirs: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """(key, our counts or None, thesis counts or None): our keys first, then thesis-only ones."""
    keys = list(ours) + [k for k in theirs if k not in ours]
    return [(k, ours.get(k), theirs.get(k)) for k in keys]


def _tables(ours: dict[str, Any], anchors: dict[str, Any]) -> list[tuple[str, dict, dict]]:
    """(title, ours, thesis) per printed table, in the order of ``thesis_results.json``."""
    out: list[tuple[str, dict, dict]] = []
    for section, body in ours.items():
        reference = anchors.get(section, {})
        if section == "llm_lvl5_variants":
            out.append((f"{section} (by level)", body, reference))
        else:
            for name, table in body.items():
                out.append((f"{section} · {name}", table, reference.get(name, {})))
    return out


def _cell(ours: dict[str, int] | None, theirs: dict[str, int] | None, metric: str) -> str:
    """``ours / thesis`` for one metric, the thesis' in red when it differs."""
    a = "—" if ours is None else str(ours[metric])
    b = "—" if theirs is None else str(theirs[metric])
    return f"{a} / {b}" if a == b else f"{a} / [red]{b}[/red]"


def replay_thesis(
    runs: list[Path] = typer.Argument(
        ...,
        help="Recorded-run JSON files (a list of runs with lvl, meta and solution), e.g. the "
        "thesis' thesis_runs.json and thesis_lvl5_runs.json.",
        show_default=False,
    ),
    fmt: str = format_option(
        "table", ("table", "json"), "table or json (our counts in thesis_results.json's shape)"
    ),
    check: bool = typer.Option(
        False, "--check", help="Exit with status 1 unless every count matches the thesis'."
    ),
) -> None:
    """Recompute the thesis' Interaction and Completeness tables from recorded runs.

    Every run is replayed through EscGridEnv to the end of its action list and scored by the
    thesis' own rules; ours are printed beside the thesis' published counts.
    """
    from rich.console import Console
    from rich.table import Table

    from escagent.metrics.anchors import anchor_source, load_anchors, strip_notes
    from escagent.metrics.recorded import RecordedRunsError, replay_files

    try:
        ours = replay_files(runs)
    except RecordedRunsError as err:
        typer.echo(f"replay-thesis: {err}", err=True)
        typer.echo("Pass JSON files holding a list of recorded runs.", err=True)
        raise typer.Exit(2) from None
    anchors = strip_notes(load_anchors())
    tables = _tables(ours, anchors)
    mismatches = sum(1 for _, mine, theirs in tables for _, a, b in _rows(mine, theirs) if a != b)
    if fmt == "json":
        typer.echo(json.dumps(ours, indent=2))
    else:
        console = Console()
        for title, mine, theirs in tables:
            table = Table(title=title, title_justify="left")
            table.add_column("group", style="bold", no_wrap=True)
            for metric in _METRICS:
                table.add_column(f"{metric}\nours / thesis", justify="right", no_wrap=True)
            table.add_column("match", no_wrap=True)
            for key, a, b in _rows(mine, theirs):
                cells = [_cell(a, b, m) for m in _METRICS]
                if a == b:
                    verdict = "[green]✓ match[/green]"
                elif b is None:
                    verdict = "[yellow]no thesis number[/yellow]"
                elif a is None:
                    verdict = "[red]✗ no runs given[/red]"
                else:
                    verdict = "[red]✗ mismatch[/red]"
                table.add_row(_LABELS.get(key, key), *cells, verdict)
            console.print(table)
        rows = sum(len(_rows(mine, theirs)) for _, mine, theirs in tables)
        summary = (
            f"all {rows} rows match the thesis"
            if mismatches == 0
            else f"{mismatches} of {rows} rows differ from the thesis"
        )
        source = anchor_source().split(":", 1)[0]
        console.print(f"{summary}. Thesis numbers: {source}.")
    if check and mismatches:
        raise typer.Exit(1)
