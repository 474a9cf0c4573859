"""``escagent levels``: list and show built-in or user level files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from escagent.cli.grammar import command_class

levels_app = typer.Typer(
    help="List the built-in levels and show any level (by name or file).", no_args_is_help=True
)

_OBJECT_NAMES = {
    "w": "wall",
    "g": "goal",
    "c": "crate",
    "p": "button",
    "d": "button door",
    "k": "key",
    "t": "key door",
    "f": "false wall",
}


def register(app: typer.Typer) -> None:
    app.add_typer(levels_app, name="levels")


@levels_app.command("list")
def list_levels() -> None:
    """A table of every built-in level (objects with counts, intended discoveries), then one of the
    shipped generated test sets (reference, levels, mechanics, size, the command that made it)."""
    from collections import Counter

    from rich.console import Console
    from rich.table import Table

    from escagent.levels import builtin_names, load_level

    table = Table(title="EscGridEnv built-in levels")
    table.add_column("name", style="bold")
    table.add_column("objects")
    table.add_column("intended discoveries")
    table.add_column("goal")
    for name in builtin_names():
        level = load_level(name)
        counts = Counter(ch for row in level.grid for ch in row if ch != ".")
        objects = ", ".join(f"{counts[ch]} {_OBJECT_NAMES[ch]}" for ch in "fwcpdktg" if counts[ch])
        goal = "random (x=19, y 6..15)" if level.random_goal else str(level.cells("g")[0])
        table.add_row(name, objects, ", ".join(d.value for d in level.discoveries), goal)
    console = Console()
    console.print(table)
    console.print(generated_sets_table())


def generated_sets_table() -> Any:
    """The shipped generated sets as a rich table, from their manifests."""
    from rich.table import Table

    from escagent.levels.generated import manifest, set_members, shipped_sets
    from escagent.levels.loader import GENERATED_PREFIX

    table = Table(
        title="Shipped generated test sets (one level: generated:<set>/<index>)", show_lines=True
    )
    table.add_column("set", style="bold", overflow="fold")
    table.add_column("levels", justify="right")
    table.add_column("mechanics")
    table.add_column("size")
    table.add_column("command (reproduces the files)", overflow="fold")
    for name in shipped_sets():
        info = manifest(name)
        table.add_row(
            f"{GENERATED_PREFIX}{name}",
            str(len(set_members(name))),
            ", ".join(info["mechanics"]),
            info["size"],
            info["command"],
        )
    return table


@levels_app.command("show", cls=command_class(positional="--level"))
def show_level(
    name: str = typer.Option(
        ..., "--level", "-l", help="A built-in level name (lvl_5) or a .level file path."
    ),
    png: Path | None = typer.Option(None, "--png", help="Also save a picture of the start state."),
    source: bool = typer.Option(False, "--source", help="Print the level file itself."),
    seed: int = typer.Option(0, help="Reset seed (draws the goal of *_rand levels)."),
) -> None:
    """Print a level's start state as a level file that loads as it is (the agent drawn as
    > v < ^ in the grid, a *_rand level's goal as drawn with SEED), its metadata as # comments."""
    from escagent.cli.paths import PathProblem, output_file
    from escagent.env import make
    from escagent.levels import LevelError, load_level

    try:
        if png is not None:
            output_file(png, "--png")
        level = load_level(name)
    except (LevelError, PathProblem) as err:
        typer.echo(str(err), err=True)
        raise typer.Exit(2) from None
    if source:
        typer.echo(level.to_text(), nl=False)
        return
    env = make(level)
    env.reset(seed=seed)
    typer.echo(shown_level(level, env.grid_text(), seed), nl=False)
    if png is not None:
        try:
            typer.echo(f"saved {env.save_png(png)}")
        except OSError as err:
            typer.echo(f"could not save the picture {png} ({err})", err=True)
            raise typer.Exit(2) from None


def shown_level(level: Any, grid_text: str, seed: int) -> str:
    """What ``levels show`` prints: comment lines, then the level file with the agent drawn in the
    grid. A random goal is fixed where ``seed`` drew it, so the text is that episode's level."""
    facing = ("right", "down", "left", "up")[level.direction]
    notes = [
        f"# {level.name}: {level.description}" if level.description else f"# {level.name}",
        f"# start {level.start} facing {facing}, max_steps {level.max_steps}, discoveries: "
        + (", ".join(d.value for d in level.discoveries) or "none"),
    ]
    shown = level
    if level.random_goal is not None:
        rg = level.random_goal
        notes.append(
            f"# goal drawn with seed {seed} (the level draws it at x={rg.x}, "
            f"y={rg.y_min}..{rg.y_max})"
        )
        shown = level.model_copy(update={"grid": tuple(grid_text.split("\n")), "random_goal": None})
    notes.append("# this text loads as a level: save it as NAME.level and pass --level NAME.level")
    return "\n".join(notes) + "\n" + shown.to_text(agent_in_grid=True)
