"""The command line's one grammar, and the older spellings it still accepts for a release.

Every command spells the same thing the same way:

* **a level**: ``--level/-l NAME`` (a built-in name or a ``.level`` file; where a command takes
  several, repeat it, and a set such as ``generated:SET`` counts as one value);
* **where the command writes**: ``--out/-o PATH`` (a file or a folder, as its help says);
  ``--png PATH`` is only an extra picture beside the command's output (``run``, ``levels show``)
  and ``run --record FILE`` the full episode record;
* **machine-readable output**: ``--format/-f json`` (the default is for people: ``text`` or
  ``table``; the memory commands also write ``md``);
* **KEY=VALUE settings** (``--backend-opt``, ``sweep --set``): the value is YAML, so ``3``,
  ``0.5``, ``true``, ``null``, ``[a, b]`` and ``{k: v}`` are typed and anything else is a string
  (:func:`parse_setting`);
* **steps**: ``--max-steps N``, the most environment steps of an episode (for the closed-loop
  agents their step budget, which the planner is told).

The older spellings (``--levels a,b``, a positional level, ``--output``, ``--save``, ``--db``,
``--export``, ``demo --png``, ``train ship --to``, ``--json``, ``--env-steps``) keep working for
one release: a command built with :func:`command_class` rewrites them to the new spelling before
it parses its arguments (:func:`rewrite`), prints a one-line deprecation note on stderr, and lists
only the new spellings in ``--help`` (the old ones are no options of it). The benchmark scripts
spell levels and their JSON output the same way (``benchmarks/cli_options.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import typer
from typer.core import TyperCommand


@dataclass(frozen=True)
class Alias:
    """An old spelling and what it becomes: ``new`` (an option that takes the old one's value),
    ``value`` (the old one was a flag: it becomes ``new value``) or, with ``split``, one ``new``
    per comma-separated item of its value."""

    old: str
    new: str
    value: str | None = None
    split: bool = False

    @property
    def replacement(self) -> str:
        return f"{self.new} {self.value}" if self.value is not None else self.new


#: Every old spelling of the grammar (a command names the ones it accepts).
ALIASES: dict[str, Alias] = {
    alias.old: alias
    for alias in (
        Alias("--levels", "--level", split=True),
        Alias("--output", "--out"),
        Alias("--save", "--out"),
        Alias("--db", "--out"),
        Alias("--export", "--out"),
        Alias("--png", "--out"),
        Alias("--to", "--out"),
        Alias("--json", "--format", value="json"),
        Alias("--env-steps", "--max-steps"),
    )
}


def deprecation(old: str, new: str) -> str:
    """The note an old spelling prints (stderr, once per use)."""
    return (
        f"note: {old} is an old spelling of {new}; it still works in this release "
        "and goes in the next (see `escagent --help`)"
    )


def rewrite(
    args: Sequence[str], accepted: Sequence[str], aliases: Mapping[str, Alias] | None = None
) -> tuple[list[str], list[str]]:
    """``args`` with the old spellings in ``accepted`` replaced by the new ones, and the notes to
    print. ``--old value`` and ``--old=value`` are both understood; nothing after ``--`` is
    touched. ``aliases`` (default :data:`ALIASES`) is where the old spellings are looked up (the
    benchmark scripts' ``--json FILE`` was a file, not a flag)."""
    table = ALIASES if aliases is None else aliases
    out: list[str] = []
    notes: list[str] = []
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            out.extend(args[i:])
            break
        name, eq, inline = token.partition("=")
        alias = table.get(name) if name in accepted else None
        if alias is None:
            out.append(token)
            i += 1
            continue
        note = deprecation(name, alias.replacement)
        if note not in notes:
            notes.append(note)
        if alias.value is not None:  # a flag that became an option with a value
            out += [alias.new, alias.value]
            i += 1
            continue
        if eq:
            raw, i = inline, i + 1
        elif i + 1 < len(args):
            raw, i = args[i + 1], i + 2
        else:  # let the command say that the option needs a value
            out.append(alias.new)
            i += 1
            continue
        items = [item.strip() for item in raw.split(",")] if alias.split else [raw]
        for item in items:
            if item:
                out += [alias.new, item]
    return out, notes


def positional_to_option(
    args: Sequence[str], option: str, takes_value: set[str]
) -> tuple[list[str], list[str]]:
    """``args`` with a bare (positional) value written as ``option VALUE``, and the note to print;
    ``takes_value`` are the command's options that read the next token as their value."""
    out: list[str] = []
    notes: list[str] = []
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            out.extend(args[i:])
            break
        if token.startswith("-"):
            step = 2 if "=" not in token and token in takes_value else 1
            out.extend(args[i : i + step])
            i += step
            continue
        out += [option, token]
        notes = [deprecation(f"a positional {option.strip('-')}", option)]
        i += 1
    return out, notes


def command_class(
    *accepted: str, positional: str | None = None, base: type[TyperCommand] = TyperCommand
) -> type[TyperCommand]:
    """A command class (``app.command(cls=...)``) that accepts the old spellings ``accepted``
    (keys of :data:`ALIASES`) and rewrites them as :func:`rewrite` does; with ``positional``
    (e.g. ``"--level"``), a bare value on the command line is that option's old spelling."""
    unknown = [name for name in accepted if name not in ALIASES]
    if unknown:
        raise ValueError(f"no such old spelling: {', '.join(unknown)} (see ALIASES)")

    class GrammarCommand(base):  # type: ignore[misc, valid-type]
        old_spellings: tuple[str, ...] = accepted
        positional_option: str | None = positional

        def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
            new, notes = rewrite(args, self.old_spellings)
            if self.positional_option is not None:
                takes_value = {
                    opt
                    for param in self.params
                    if param.param_type_name == "option" and not getattr(param, "is_flag", False)
                    for opt in param.opts
                }
                new, more = positional_to_option(new, self.positional_option, takes_value)
                notes += more
            for note in notes:
                typer.echo(note, err=True)
            return list(super().parse_args(ctx, new))

    GrammarCommand.__name__ = f"{base.__name__}WithOldSpellings"
    return GrammarCommand


def parse_setting(item: str, flag: str, example: str) -> tuple[str, Any]:
    """One ``KEY=VALUE`` of ``flag``, the value read as YAML (what the sweep configs are written
    in). A bad item is a ``ValueError`` that shows ``example``."""
    import yaml

    key, eq, raw = item.partition("=")
    if not eq or not key.strip():
        raise ValueError(f"{flag} takes KEY=VALUE (e.g. {example}), got {item!r}")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as err:
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ValueError(f"{flag} {item!r}: the value is not YAML ({problem})") from None
    return key.strip(), value


def format_option(default: str, choices: Sequence[str], what: str = "") -> Any:
    """The ``--format/-f`` option of a command: one of ``choices`` (``json`` among them), checked
    by the parser (a wrong one is answered with the choices)."""
    allowed = tuple(choices)

    def check(value: str) -> str:
        if value not in allowed:
            raise typer.BadParameter(f"{value!r} is not one of {', '.join(allowed)}")
        return value

    shown = what or f"{default} (for people) or json"
    return typer.Option(
        default,
        "--format",
        "-f",
        parser=check,
        metavar="[" + "|".join(allowed) + "]",
        help=f"Output format: {shown}.",
    )


#: The grammar in a few lines, for ``escagent --help``.
HELP = (
    "[bold]One grammar[/] for every command: a level is --level/-l NAME (repeat it for several); "
    "what a command writes goes to --out/-o PATH (--png is an extra picture); machine-readable "
    "output is --format json; KEY=VALUE settings (--backend-opt, --set) take YAML values; "
    "--max-steps N caps an episode's environment steps. Older spellings (--levels a,b, --output, "
    "--save, --db, --export, --json, --env-steps) still work for this release and print a note."
)
