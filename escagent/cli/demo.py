"""``escagent demo``: play a fixed action string on a level, printing every state."""

from __future__ import annotations

from pathlib import Path

import typer

from escagent.cli.grammar import command_class


def register(app: typer.Typer) -> None:
    app.command("demo", cls=command_class("--png"))(demo)


def demo(
    level: str = typer.Option("lvl_1", "--level", "-l", help="Built-in level name or .level file."),
    actions: str = typer.Option(
        "2" * 14,
        help="Action digits: 0 turn left, 1 turn right, "
        "2 forward. The default walks lvl_1's shortest path.",
    ),
    png: Path = typer.Option(
        Path("out/demo.png"), "--out", "-o", help="Where to save the final frame (PNG)."
    ),
    seed: int = typer.Option(0, help="Reset seed."),
) -> None:
    """Play ACTIONS on LEVEL, print the ASCII state after every step and save a PNG."""
    from escagent.env import make

    bad = sorted(set(actions) - set("012"))
    if bad:
        typer.echo(f"--actions may only hold 0, 1 and 2; got {''.join(bad)!r}", err=True)
        raise typer.Exit(2)
    env = make(level)
    env.reset(seed=seed)
    typer.echo(f"start\n{env.ascii()}\n")
    terminated = False
    for i, ch in enumerate(actions, start=1):
        _, reward, terminated, truncated, info = env.step(int(ch))
        what = "; ".join(e.kind for e in info["events"])
        typer.echo(f"step {i}: action {ch} ({what})\n{env.ascii()}\n")
        if terminated or truncated:
            break
    outcome = (
        f"goal reached in {env.step_count} steps, reward {reward:.3f}"
        if terminated
        else f"goal not reached after {env.step_count} steps"
    )
    typer.echo(outcome)
    typer.echo(f"saved {env.save_png(png)}")
