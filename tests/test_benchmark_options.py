"""The benchmark scripts spell levels and their JSON output as the CLI does (``--level/-l``
repeated, ``--out/-o FILE``); the old ``--levels a,b`` and ``--json FILE`` still parse to the
same, with the CLI's deprecation note (issue 17 review: the scripts were outside the grammar)."""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
_SPEC = importlib.util.spec_from_file_location("cli_options", BENCHMARKS / "cli_options.py")
assert _SPEC is not None and _SPEC.loader is not None
cli_options = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(cli_options)  # by path: the benchmarks folder stays off sys.path
add_levels, add_out, parse = cli_options.add_levels, cli_options.add_out, cli_options.parse


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_levels(parser, ["lvl_1", "lvl_3"])
    add_out(parser)
    parser.add_argument("--seeds", type=int, default=1)
    return parser


@pytest.mark.parametrize(
    "argv",
    [
        ["-l", "lvl_5", "--level", "lvl_9", "-o", "x.json", "--seeds", "2"],
        ["--levels", "lvl_5,lvl_9", "--json", "x.json", "--seeds", "2"],
        ["--levels=lvl_5, lvl_9", "--json=x.json", "--seeds", "2"],
        ["--levels", "lvl_5", "--levels", "lvl_9", "--out", "x.json", "--seeds=2"],
    ],
)
def test_new_and_old_spellings_parse_the_same(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    args = parse(_parser(), argv)
    assert (args.levels, args.out, args.seeds) == (["lvl_5", "lvl_9"], "x.json", 2)
    noted = capsys.readouterr().err
    assert ("old spelling of --level" in noted) == any(a.startswith("--levels") for a in argv)
    assert ("--json is an old spelling of --out" in noted) == any(
        a.startswith("--json") for a in argv
    )


def test_defaults_without_the_options() -> None:
    args = parse(_parser(), [])
    assert (args.levels, args.out) == (["lvl_1", "lvl_3"], "")


SCRIPTS = sorted(
    p.name
    for p in BENCHMARKS.glob("*.py")
    if p.name != "cli_options.py" and "cli_options" in p.read_text(encoding="utf-8")
)


def test_every_script_with_levels_or_json_output_uses_the_grammar() -> None:
    for path in BENCHMARKS.glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert 'add_argument("--levels"' not in text, path.name
        assert 'add_argument("--json"' not in text, path.name
    assert len(SCRIPTS) >= 7


@pytest.mark.parametrize("script", SCRIPTS)
def test_script_help_shows_the_new_spellings(script: str) -> None:
    done = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), "--help"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert "--levels" not in done.stdout and "--json" not in done.stdout
    assert "--level" in done.stdout or "--out" in done.stdout
