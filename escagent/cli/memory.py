"""``escagent memory``: inspect, compare, share and prune the discovered world models."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from escagent.cli.grammar import command_class

if TYPE_CHECKING:
    from escagent.memory import MemoryStore, Status

memory_app = typer.Typer(
    help=(
        "Inspect the memory of verified discoveries: the world model (NLWM) it forms, how it "
        "changed, how it compares with a level's gold rules; export, import and forget rules."
    ),
    no_args_is_help=True,
)

FORMATS = ("table", "md", "json")
NAME_HELP = "Memory (namespace) inside the database."
DB_HELP = (
    "Memory database: a file, or 'global' for your shared memory (memory.db in the user data "
    "folder); default: $ESCAGENT_MEMORY_DB, else required."
)


def register(app: typer.Typer) -> None:
    app.add_typer(memory_app, name="memory")


def _fail(message: str, code: int = 2) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def _store(db: Path | None, *, must_exist: bool = True, read_only: bool = False) -> MemoryStore:
    """The memory database; ``read_only`` for commands that only read (they open the file
    read-only and never create, migrate or change it)."""
    from escagent.memory import MemoryStore, MemoryStoreError

    path = _chosen(db)
    if must_exist and not path.exists():
        raise _fail(
            f"no memory database at {path}; run an agent with --memory-db {path}, or "
            "`escagent memory import FILE` to create one"
        )
    if path.is_dir():
        raise _fail(f"--memory-db {path}: this is a folder; give a file name")
    try:
        return MemoryStore(path, read_only=read_only)
    except MemoryStoreError as err:
        raise _fail(str(err)) from None


def _chosen(db: Path | None) -> Path:
    """The database the command was asked for (see :func:`~escagent.memory.store.chosen_db_path`);
    said on stderr when it was not given on the command line."""
    from escagent.memory.store import ENV_DB, GLOBAL_DB, MemoryLocationError, chosen_db_path

    try:
        path = chosen_db_path(db)
    except MemoryLocationError as err:
        raise _fail(str(err)) from None
    if db is None:
        typer.echo(f"memory database: {path} (from ${ENV_DB})", err=True)
    elif str(db) == GLOBAL_DB:
        typer.echo(f"memory database: {path} (the shared global memory)", err=True)
    return path


def _check_memory(store: MemoryStore, name: str) -> None:
    names = store.memories()
    if name not in names:
        raise _fail(
            f"memory {name!r} is not in {store.path}; memories there: "
            + (", ".join(names) or "none yet")
        )


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise _fail(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")


def _emit(
    title: str, columns: list[str], rows: list[list[Any]], fmt: str, footer: str = ""
) -> None:
    """Print rows as a rich table or a markdown table (JSON is handled by each command)."""
    if fmt == "md":
        lines = [f"### {title}", "", "| " + " | ".join(columns) + " |"]
        lines.append("|" + "|".join("---" for _ in columns) + "|")
        for row in rows:
            cells = [str(c).replace("|", "\\|").replace("\n", " ") for c in row]
            lines.append("| " + " | ".join(cells) + " |")
        typer.echo("\n".join(lines) + ("\n\n" + footer if footer else "") + "\n")
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for col in columns:
        table.add_column(col, overflow="fold")
    for row in rows:
        table.add_row(*(str(c) for c in row))
    console = Console()
    console.print(table)
    if footer:
        console.print(footer)


@memory_app.command("list")
def list_memories(
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
) -> None:
    """The memories in a database, with their rule counts."""
    store = _store(memory_db, read_only=True)
    rows = []
    for name in store.memories():
        records = store.rules(name)
        verified = sum(r.status == "verified" for r in records)
        rows.append([name, verified, len(records), len(store.versions(name))])
    _emit(f"memories in {store.path}", ["memory", "verified", "rules", "versions"], rows, "table")


@memory_app.command("show")
def show(
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
    fmt: str = typer.Option("table", "--format", "-f", help="table, md or json."),
    all_rules: bool = typer.Option(
        False, "--all", help="Also list hypotheses, given, refuted and retracted rules."
    ),
) -> None:
    """The discoveries (rule, sentence, evidence counts, where first verified) and the NLWM."""
    from escagent.memory import Memory

    _check_format(fmt)
    store = _store(memory_db, read_only=True)
    _check_memory(store, memory)
    mem = Memory(store, memory)
    first = {d.rule: d.where() for d in mem.discoveries()}
    statuses: list[Status] | None = None if all_rules else ["verified"]
    records = mem.rules(statuses)
    text = mem.world_model_text()
    if fmt == "json":
        out = {
            "memory": memory,
            "database": str(store.path),
            "world_model": text,
            "rules": [
                {
                    **r.model_dump(exclude={"memory"}),
                    "verified_where": first.get(r.rule),
                }
                for r in records
            ],
        }
        typer.echo(json.dumps(out, indent=2))
        return
    rows = []
    for r in records:
        row = [r.rule, r.sentence, r.confirmations, r.contradictions, first.get(r.rule, "-")]
        rows.append([r.status, *row] if all_rules else row)
    columns = ["rule", "sentence", "for", "against", "first verified"]
    if all_rules:
        columns = ["status", *columns]
    footer = "World model (NLWM):\n" + (text or "(empty: nothing verified yet)")
    _emit(f"memory {memory!r}: {len(records)} rule(s)", columns, rows, fmt, footer)


@memory_app.command("history")
def history(
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
    fmt: str = typer.Option("table", "--format", "-f", help="table, md or json."),
) -> None:
    """How the world model changed, version by version, and what caused each change."""
    from escagent.memory import Memory

    _check_format(fmt)
    store = _store(memory_db, read_only=True)
    _check_memory(store, memory)
    versions = Memory(store, memory).history()
    if fmt == "json":
        typer.echo(json.dumps([v.model_dump() for v in versions], indent=2))
        return
    rows = [
        [v.version, v.created_at[:19].replace("T", " "), v.change, ", ".join(v.rules_changed),
         len(v.rules), v.cause]
        for v in versions
    ]  # fmt: skip
    footer = "" if versions else "(no versions yet: nothing was ever verified)"
    columns = ["version", "when (UTC)", "change", "rules", "size", "cause"]
    _emit(f"history of memory {memory!r}", columns, rows, fmt, footer)


@memory_app.command("diff")
def diff(
    gold: str = typer.Option(..., "--gold", "-g", help="Level whose gold rules to compare with."),
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
    fmt: str = typer.Option("table", "--format", "-f", help="table, md or json."),
) -> None:
    """Discovered versus gold rules of a level, with precision and recall."""
    from escagent.levels import LevelError, load_level
    from escagent.memory import Memory

    _check_format(fmt)
    try:
        level = load_level(gold)
    except LevelError as err:
        raise _fail(str(err)) from None
    store = _store(memory_db, read_only=True)
    _check_memory(store, memory)
    s = Memory(store, memory).score(level)
    if fmt == "json":
        typer.echo(s.model_dump_json(indent=2))
        return
    hits = {h.rule: h for h in s.verified_at}
    rows: list[list[Any]] = []
    for rule in s.gold:
        if rule in hits:
            h = hits[rule]
            where = f"{h.level} ep {h.episode} step {h.step}" if h.step is not None else "given"
            calls = "-" if h.llm_calls is None else h.llm_calls
            rows.append(["found", rule, where, calls])
        else:
            rows.append(["MISSING", rule, "-", "-"])
    rows += [["extra (true)", r, "-", "-"] for r in s.extra]
    rows += [["WRONG", r, "-", "-"] for r in s.wrong]
    rows += [["other level", r, "-", "-"] for r in s.off_level]
    precision = "n/a (nothing about this level)" if s.precision is None else f"{s.precision:.2f}"
    footer = (
        f"precision {precision}   recall {s.recall:.2f}   "
        f"({len(s.found)} of {len(s.gold)} gold rules verified)"
    )
    columns = ["", "rule", "first verified", "LLM calls until then"]
    _emit(f"memory {memory!r} vs gold rules of {level.name}", columns, rows, fmt, footer)


@memory_app.command("export", cls=command_class("--output"))
def export(
    output: Path | None = typer.Option(None, "--out", "-o", help="File (default: stdout)."),
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
) -> None:
    """Write a memory as JSON (rules, statuses, counts, the NLWM) to share or hand-edit."""
    from escagent.cli.paths import PathProblem, output_file
    from escagent.memory import Memory

    if output is not None:
        try:
            output_file(output, "--out")
        except PathProblem as err:
            raise _fail(str(err)) from None
    store = _store(memory_db, read_only=True)
    _check_memory(store, memory)
    text = json.dumps(Memory(store, memory).export(), indent=2) + "\n"
    if output is None:
        typer.echo(text, nl=False)
        return
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(text, encoding="utf-8")
    except OSError as err:
        raise _fail(f"could not write {output} ({err.strerror or err})") from None
    typer.echo(f"wrote {output}", err=True)


@memory_app.command("import")
def import_(
    file: Path = typer.Argument(..., help="A JSON export, or a JSON list of rule texts."),
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
) -> None:
    """Add the rules of a JSON file; they are marked "given" until the environment confirms
    them (refuted and retracted rules in the file are skipped)."""
    from escagent.cli.paths import PathProblem, output_file
    from escagent.memory import Memory, MemoryImportError, load_json

    try:
        data = load_json(file)
        target = _chosen(memory_db)
        if not target.exists():
            output_file(target, "--memory-db")
        store = _store(target, must_exist=False)
        imported, skipped = Memory.open(store, memory).import_data(data)
    except (MemoryImportError, PathProblem) as err:
        raise _fail(str(err)) from None
    typer.echo(f"imported {len(imported)} rule(s) into memory {memory!r} of {store.path}")
    if skipped:
        typer.echo(f"skipped {len(skipped)} (refuted, retracted or already held): "
                   + ", ".join(skipped))  # fmt: skip


@memory_app.command("forget")
def forget(
    rule: str = typer.Argument(..., help='A rule in canonical form, e.g. "passable(brown)".'),
    memory: str = typer.Option("default", "--memory", "-m", help=NAME_HELP),
    memory_db: Path | None = typer.Option(None, "--memory-db", help=DB_HELP),
) -> None:
    """Remove a rule (and its evidence) from a memory; the world model gets a new version."""
    from escagent.memory import Memory, RuleSyntaxError, parse_rule

    try:
        parsed = parse_rule(rule)
    except RuleSyntaxError as err:
        raise _fail(str(err)) from None
    store = _store(memory_db)
    _check_memory(store, memory)
    if not Memory(store, memory).forget(parsed):
        held = ", ".join(r.rule for r in store.rules(memory)) or "none"
        raise _fail(f"memory {memory!r} does not hold {parsed.text}; it holds: {held}", 1)
    typer.echo(f"forgot {parsed.text} in memory {memory!r}")
