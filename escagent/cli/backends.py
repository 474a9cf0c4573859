"""``escagent backends``: which LLM backends are installed here, and whether each one works."""

from __future__ import annotations

from pathlib import Path

import typer

backends_app = typer.Typer(
    help="LLM backends: built-in ones and plugins from the 'escagent.backends' entry points.",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(backends_app, name="backends")


@backends_app.command("list")
def list_backends(
    ollama_model: str | None = typer.Option(
        None, "--ollama-model", help="Model the ollama check looks for (default qwen2.5:14b)."
    ),
    ollama_host: str | None = typer.Option(
        None, "--ollama-host", help="Ollama server to check (default: OLLAMA_HOST or localhost)."
    ),
    gguf: Path | None = typer.Option(
        None, "--gguf", help="GGUF file the llamacpp check looks for (default: the packaged model)."
    ),
) -> None:
    """A table of every backend: name, where it comes from, and whether it is usable here (why)."""
    from rich.console import Console
    from rich.table import Table

    from escagent.backends.registry import DEFAULT_BACKEND, check_backend, discover

    options: dict[str, dict[str, object]] = {
        "ollama": {"model": ollama_model, "host": ollama_host},
        "llamacpp": {"model_path": gguf},
    }
    table = Table(title="escagent LLM backends")
    table.add_column("name", style="bold")
    table.add_column("source")
    table.add_column("usable here")
    table.add_column("reason")
    for name, info in sorted(discover().items()):
        usable, reason = check_backend(name, **options.get(name, {}))
        label = f"{name} (default)" if name == DEFAULT_BACKEND else name
        verdict = "[green]yes[/green]" if usable else "[red]no[/red]"
        table.add_row(label, info.origin, verdict, reason)
    Console().print(table)
