"""``escagent prompt``: show the exact messages an agent sends, and the built-in templates."""

from __future__ import annotations

import json

import typer

from escagent.cli.grammar import command_class, format_option

prompt_app = typer.Typer(
    help="Show the exact prompts the single-shot agent sends, and list the prompt templates.",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(prompt_app, name="prompt")


@prompt_app.command("show", cls=command_class("--json"))
def show(
    level: str = typer.Option("lvl_1", "--level", "-l", help="Built-in level name or .level file."),
    nlwm: str = typer.Option("none", help="none | gold (the thesis' statements for the level)."),
    prompt: str = typer.Option("base", help="base (zero-shot) | cot (one worked example)."),
    encoding: str = typer.Option("matrix", help="matrix | text (the thesis' encodings)."),
    seed: int | None = typer.Option(None, help="Reset seed (draws the goal of *_rand levels)."),
    fmt: str = format_option("text", ("text", "json"), "text or json (a list of {role, content})"),
) -> None:
    """Print the messages the single-shot agent would send for LEVEL: system, then user."""
    from escagent.env import make
    from escagent.prompts import TemplateError
    from escagent.thesis import prompting

    choices = {
        "nlwm": (nlwm if not prompting.is_nlwm_choice(nlwm) else "none", prompting.NLWM_CHOICES),
        "prompt": (prompt, prompting.PROMPT_CHOICES),
        "encoding": (encoding, prompting.ENCODING_CHOICES),
    }
    for option, (value, allowed) in choices.items():
        if value not in allowed:
            typer.echo(
                f"error: --{option} must be one of {', '.join(allowed)}, got {value!r}", err=True
            )
            raise typer.Exit(2)
    try:
        env = make(level)
        env.reset(seed=seed)
        messages = prompting.build_messages(env, env.level.name, nlwm, prompt, encoding)
    except (ValueError, TemplateError, OSError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    if fmt == "json":
        typer.echo(json.dumps(messages, ensure_ascii=False, indent=2))
        return
    for message in messages:
        typer.echo(f"===== {message['role']} =====")
        typer.echo(message["content"])


@prompt_app.command("list")
def list_prompts() -> None:
    """List the built-in prompt templates with their variables and descriptions."""
    from escagent.prompts import list_templates, load_template

    for name in list_templates():
        tpl = load_template(name)
        variables = ", ".join(f"{v.name}: {v.type}" for v in tpl.variables.values()) or "none"
        typer.echo(f"{name}  (variables: {variables})")
        if tpl.description:
            typer.echo(f"    {tpl.description}")
