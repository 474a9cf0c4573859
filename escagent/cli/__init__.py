"""The ``escagent`` command line: one typer app, one module per command group.

Each module in :data:`COMMAND_MODULES` exposes ``register(app)`` and adds its commands or sub-apps;
modules import their heavy dependencies inside the commands, so ``escagent --help`` is instant.
"""

from __future__ import annotations

import importlib

import typer

from escagent.cli.grammar import HELP as GRAMMAR_HELP

COMMAND_MODULES: tuple[str, ...] = (
    "levels",
    "levels_generate",
    "demo",
    "replay",
    "run",
    "prompt",
    "backends",
    "sweep",
    "report",
    "rl",
    "memory",
    "memory_score",
    "curriculum",
    "view",
    "train",
    "train_fit",
    "train_iterate",
)

app = typer.Typer(
    name="escagent",
    help=(
        "Closed-loop LLM agents that discover EscGridEnv's rules, verify them in the environment "
        "and keep them as a natural-language world model (NLWM); plus the thesis' single-shot "
        "baseline, reproduced exactly.\n\n"
        "[bold]Agents[/] (escagent run --agent NAME): single-shot (the thesis' baseline), "
        "feedback (closed loop), discovery (closed loop + verified memory), and the LLM-free "
        "yardsticks oracle, explorer, random (and ppo with the 'rl' extra).\n\n"
        "[bold]Backends[/] (--backend NAME): llamacpp (default: the embedded Gemma 3 270M, no "
        "server), ollama, langchain (any LangChain chat model), random, scripted, and plugins.\n\n"
        "[bold]Try[/]: escagent levels show --level lvl_3 | escagent run --agent discovery "
        "--level lvl_1 --llm-calls 4 | escagent memory show | escagent run --agent single-shot "
        "--level lvl_5 --nlwm gold | escagent sweep CONFIG, then escagent report DB.\n\n"
        + GRAMMAR_HELP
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
