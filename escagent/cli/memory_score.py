"""``escagent memory score``: a memory's world model scored by what it predicts on held-out levels
(see :mod:`escagent.memory.predict`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

#: The thesis' curriculum levels: their gold rule sets together are "the thesis' gold NLWM".
THESIS_LEVELS = ("lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12")
REFERENCES = ("empty", "thesis-gold", "true")


def register(app: typer.Typer) -> None:
    from escagent.cli.grammar import command_class

    from .memory import memory_app

    memory_app.command("score", cls=command_class("--levels"))(score_memory)


def reference_rules(name: str, level: str) -> list[Any]:
    """A reference rule set: ``empty``; ``thesis-gold`` (the gold rules of the thesis' curriculum
    levels together); ``true`` (the complete true world model of ``level``)."""
    from escagent.memory import gold_rules
    from escagent.memory.predict import true_rules

    if name == "empty":
        return []
    if name == "thesis-gold":
        return sorted({r for lv in THESIS_LEVELS for r in gold_rules(lv)}, key=lambda r: r.text)
    return true_rules(level)


def score_memory(
    levels: list[str] = typer.Option(
        ...,
        "--level",
        "-l",
        help="Levels to trace (repeatable): a level, or a set such as generated:test-crate_button.",
    ),
    memory_db: Path | None = typer.Option(None, "--memory-db", help="Memory database."),
    memory: list[str] = typer.Option(
        [], "--memory", "-m", help="Memories to score (repeatable; default: every memory)."
    ),
    reference: list[str] = typer.Option(
        [], "--reference", "-r", help="Also score: empty, thesis-gold, true (repeatable)."
    ),
    traces: int = typer.Option(3, "--traces", min=1, help="Random-action episodes per level."),
    steps: int = typer.Option(300, "--steps", min=1, help="Steps per trace."),
    seed: int = typer.Option(0, "--seed", help="Seed of the first trace."),
    fmt: str = typer.Option("table", "--format", "-f", help="table, md or json."),
) -> None:
    """Next-step prediction by a memory's verified rules on random-action traces: accuracy over
    all steps and over interaction steps, and the share of interactions predicted unknown."""
    from escagent.levels import LevelError, load_level
    from escagent.levels.generated import expand_levels, is_set_reference
    from escagent.memory import Memory
    from escagent.memory.predict import pool_scores, random_traces, score_steps

    from .memory import _check_format, _check_memory, _emit, _fail, _store

    _check_format(fmt)
    bad = [r for r in reference if r not in REFERENCES]
    if bad:
        raise _fail(f"--reference {bad[0]!r}: choose from {', '.join(REFERENCES)}")
    if memory_db is None and not reference:
        raise _fail("give --memory-db (and optionally --memory), or a --reference rule set")
    groups: dict[str, list[str]] = {}
    try:
        for ref in levels:
            members = expand_levels([ref]) if is_set_reference(ref) else [ref]
            for member in members:
                load_level(member)
            groups[ref] = members
    except LevelError as err:
        raise _fail(str(err)) from None
    sources: list[tuple[str, Any]] = []
    if memory_db is not None:
        store = _store(memory_db, read_only=True)
        names = memory or store.memories()
        for name in names:
            _check_memory(store, name)
            sources.append((f"memory {name}", Memory(store, name).verified()))
    sources += [(r, None) for r in reference]
    results: list[dict[str, Any]] = []
    for group, members in groups.items():
        recorded = {m: random_traces(m, traces, steps, seed) for m in members}
        for label, rules in sources:
            pooled = []
            for member, trace in recorded.items():
                chosen = rules if rules is not None else reference_rules(label, member)
                pooled.append(score_steps(chosen, trace))
            results.append({"levels": group, "rules": label, **pool_scores(pooled).model_dump()})
    if fmt == "json":
        typer.echo(json.dumps(results, indent=2))
        return
    columns = [
        "levels",
        "rules",
        "steps",
        "interactions",
        "accuracy",
        "interaction acc.",
        "unknown",
    ]
    rows = [
        [
            r["levels"],
            r["rules"],
            r["steps"],
            r["interaction_steps"],
            _pct(r["accuracy"]),
            _pct(r["interaction_accuracy"]),
            _pct(r["unknown_fraction"]),
        ]
        for r in results
    ]
    footer = (
        f"{traces} random-action trace(s) of up to {steps} steps per level, seeds {seed}.."
        f"{seed + traces - 1}; unknown = share of interaction steps no rule covers"
    )
    _emit("world model as next-step prediction", columns, rows, fmt, footer)


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.1%}"
