"""The benchmark scripts' options in the command line's grammar (:mod:`escagent.cli.grammar`):
``--level/-l NAME`` repeated for levels, ``--out/-o FILE`` for the JSON numbers a script writes.
Their old spellings (``--levels a,b``, ``--json FILE``) still work for a release, with the same
one-line note on stderr as the CLI's."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from escagent.cli.grammar import ALIASES, Alias, rewrite

#: The old spellings of the benchmark scripts: ``--json FILE`` named the output file.
OLD = {**ALIASES, "--json": Alias("--json", "--out")}


def add_levels(
    parser: argparse.ArgumentParser, default: Sequence[str], help: str = "", shown: str = ""
) -> None:
    """``--level/-l NAME`` (repeat it); without one, ``default`` (``shown`` in the help)."""
    shown = shown or ", ".join(default) or "none"
    parser.add_argument(
        "--level",
        "-l",
        dest="levels",
        action="append",
        default=None,
        metavar="NAME",
        help=f"{help or 'a level'} (repeat the option; default: {shown})",
    )
    parser.set_defaults(_default_levels=list(default))


def add_out(
    parser: argparse.ArgumentParser, help: str = "also write the numbers here (JSON)"
) -> None:
    """``--out/-o FILE``: the JSON file of the script's numbers."""
    parser.add_argument("--out", "-o", default="", metavar="FILE", help=help)


def parse(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse ``argv`` (default: the command line) after rewriting the old spellings."""
    args, notes = rewrite(list(sys.argv[1:] if argv is None else argv), ["--levels", "--json"], OLD)
    for note in notes:
        print(note, file=sys.stderr)
    parsed = parser.parse_args(args)
    if hasattr(parsed, "_default_levels"):
        if parsed.levels is None:
            parsed.levels = parsed._default_levels
        del parsed._default_levels
    return parsed
