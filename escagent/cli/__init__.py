"""The ``escagent`` command line: one typer app, one module per command group.

Each module in :data:`COMMAND_MODULES` exposes ``register(app)`` and adds its commands or sub-apps;
modules import their heavy dependencies inside the commands, so ``escagent --help`` is instant.
"""

from __future__ import annotations

import importlib

import typer

COMMAND_MODULES: tuple[str, ...] = (
    "levels",
    "demo",
    "replay",
    "run",
    "prompt",
    "backends",
    "sweep",
    "report",
    "rl",
    "memory",
    "curriculum",
)

app = typer.Typer(
    name="escagent",
    help=(
        "Closed-loop LLM agents that discover EscGridEnv's rules, verify them in the environment "
        "and keep them as a natural-language world model; plus the thesis' single-shot "
        "baseline.\n\n"
        "Start with `escagent levels list`, then `escagent run --help`."
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode="rich",
)


def _register_all() -> None:
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"escagent.cli.{name}")
        module.register(app)


_register_all()


def main() -> None:
    """Console-script entry point."""
    app()
