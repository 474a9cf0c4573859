"""One command-line grammar: the new spellings, the old ones as working hidden aliases (each maps
to its new spelling and prints a note), help that shows only the new ones, typo suggestions."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from escagent.cli import app
from escagent.cli.grammar import (
    ALIASES,
    command_class,
    parse_setting,
    positional_to_option,
    rewrite,
)
from escagent.cli.run import parse_backend_opts

OLD = sorted(ALIASES)
ROOT = typer.main.get_command(app)


def commands(group: Any = ROOT, path: tuple[str, ...] = ()) -> list[Any]:
    """Every (path, command) of the app (typer's groups have ``commands``)."""
    out = []
    for name, command in getattr(group, "commands", {}).items():
        if hasattr(command, "commands"):
            out += commands(command, (*path, name))
        else:
            out.append(((*path, name), command))
    return out


def find(*path: str) -> Any:
    return dict(commands())[path]


def params(path: tuple[str, ...], args: list[str]) -> dict[str, Any]:
    """What ``args`` parse to for the command at ``path`` (nothing runs)."""
    command = find(*path)
    with command.make_context(" ".join(path), list(args)) as ctx:
        return dict(ctx.params)


def invoke(*args: str) -> Any:
    return CliRunner().invoke(app, list(args), catch_exceptions=False)


# ----------------------------------------------------------------------------- rewriting


@pytest.mark.parametrize(
    ("args", "new"),
    [
        (["--levels", "lvl_1,lvl_3"], ["--level", "lvl_1", "--level", "lvl_3"]),
        (["--levels=lvl_1, lvl_3"], ["--level", "lvl_1", "--level", "lvl_3"]),
        (["--save", "out/x"], ["--out", "out/x"]),
        (["--output=f.json"], ["--out", "f.json"]),
        (["--db", "a.sqlite", "-w", "2"], ["--out", "a.sqlite", "-w", "2"]),
        (["--json", "--seed", "1"], ["--format", "json", "--seed", "1"]),
        (["--env-steps", "40"], ["--max-steps", "40"]),
        (["--", "--json"], ["--", "--json"]),  # nothing after -- is an option
        (["--save"], ["--out"]),  # the command then says that --out needs a value
    ],
)
def test_rewrite_maps_each_old_spelling_to_the_new_one(args: list[str], new: list[str]) -> None:
    rewritten, notes = rewrite(args, OLD)
    assert rewritten == new
    if args[0] != "--":
        assert len(notes) == 1 and args[0].split("=")[0] in notes[0] and new[0] in notes[0]


def test_a_bare_value_becomes_the_option_it_was_the_old_spelling_of() -> None:
    args, notes = positional_to_option(
        ["--png", "a.png", "lvl_1", "--source"], "--level", {"--png"}
    )
    assert args == ["--png", "a.png", "--level", "lvl_1", "--source"]
    assert notes == ["note: a positional level is an old spelling of --level; it still works in "
                     "this release and goes in the next (see `escagent --help`)"]  # fmt: skip
    assert positional_to_option(["--png=a.png"], "--level", {"--png"}) == (["--png=a.png"], [])


def test_only_the_old_spellings_a_command_accepts_are_rewritten() -> None:
    assert rewrite(["--json"], ["--save"]) == (["--json"], [])
    with pytest.raises(ValueError, match="no such old spelling"):
        command_class("--jsn")


# ----------------------------------------------------------------------------- each command

#: (command, old arguments, the same in the new grammar)
EQUIVALENT = [
    (("run",), ["--save", "d", "--json"], ["--out", "d", "--format", "json"]),
    (("run",), ["--json", "-l", "lvl_3"], ["-f", "json", "--level", "lvl_3"]),
    (("prompt", "show"), ["--json"], ["--format", "json"]),
    (("replay-thesis",), ["runs.json", "--json"], ["runs.json", "--format", "json"]),
    (
        ("curriculum",),
        ["--levels", "lvl_1,lvl_3", "--json", "--env-steps", "9"],
        ["--level", "lvl_1", "--level", "lvl_3", "--format", "json", "--max-steps", "9"],
    ),
    (("memory", "export"), ["--output", "f.json"], ["--out", "f.json"]),
    (
        ("memory", "score"),
        ["--levels", "lvl_1", "--levels", "lvl_3"],
        ["-l", "lvl_1", "-l", "lvl_3"],
    ),
    (("sweep",), ["cfg.yaml", "--db", "x.sqlite"], ["cfg.yaml", "--out", "x.sqlite"]),
    (("rl", "train"), ["--levels", "generated:false_wall@8x8"], ["-l", "generated:false_wall@8x8"]),
    (("rl", "train"), ["--levels", "lvl_1,lvl_3"], ["--level", "lvl_1", "--level", "lvl_3"]),
    (("rl", "eval"), ["--db", "e.sqlite"], ["--out", "e.sqlite"]),
    (("view",), ["runs", "--export", "site"], ["runs", "--out", "site"]),
    (("demo",), ["--png", "a.png"], ["--out", "a.png"]),
    (
        ("train", "data"),
        ["-o", "d.jsonl", "--env-steps", "9"],
        ["-o", "d.jsonl", "--max-steps", "9"],
    ),
    (("train", "ship"), ["runs/p", "--to", "out/p"], ["runs/p", "-o", "out/p"]),
    (("levels", "show"), ["lvl_1", "--seed", "2"], ["--level", "lvl_1", "--seed", "2"]),
    (("levels", "show"), ["--png", "x.png", "lvl_2"], ["--png", "x.png", "-l", "lvl_2"]),
]


@pytest.mark.parametrize(("path", "old", "new"), EQUIVALENT, ids=lambda v: str(v))
def test_every_old_spelling_parses_to_what_the_new_one_does(
    path: tuple[str, ...], old: list[str], new: list[str]
) -> None:
    assert params(path, old) == params(path, new)


def test_no_command_lists_an_old_spelling_in_its_help() -> None:
    checked = 0
    for path, command in commands():
        opts = {o for p in command.params for o in getattr(p, "opts", [])}
        legacy = set(getattr(command, "old_spellings", ()))
        assert not legacy & opts, path  # an accepted old spelling is no option of the command
        hidden = opts & {"--levels", "--output", "--save", "--db", "--export", "--json", "--to"}
        assert not hidden, (path, hidden)
        assert "--env-steps" not in opts, path
        checked += 1
    assert checked >= 20
    shown = invoke("run", "--help").output
    for old in ("--save", "--json", "--env-steps", "--levels"):
        assert old not in shown, old
    for new in ("--out", "--format", "--max-steps", "--level"):
        assert new in shown


def test_run_help_still_shows_every_agent_option_with_its_description() -> None:
    from escagent.agents.registry import parameters, resolve

    shown = " ".join(invoke("run", "--help").output.split())
    for agent in ("feedback", "discovery", "explorer", "single-shot"):
        for name in parameters(resolve(agent)).named:
            if name in ("backend", "model", "backend_options", "max_steps", "env_steps"):
                continue  # common options (--max-steps is a loop agent's env_steps)
            assert f"--{name.replace('_', '-')}:" in shown, (agent, name)
    assert "--max-steps: budget: environment steps of the episode." in shown


# ----------------------------------------------------------------------------- end to end


def test_a_positional_level_still_shows_the_level(tmp_path: Path) -> None:
    new, old = invoke("levels", "show", "--level", "lvl_1"), invoke("levels", "show", "lvl_1")
    assert new.exit_code == old.exit_code == 0
    assert new.stdout == old.stdout and "lvl_1" in new.stdout
    assert "note: a positional level is an old spelling of --level" in old.stderr
    assert "note" not in new.stderr
    assert invoke("levels", "show").exit_code == 2  # no level at all


def test_old_run_spellings_give_the_same_episode(tmp_path: Path) -> None:
    base = ["run", "--agent", "random", "--level", "lvl_1", "--max-steps", "5", "--seed", "0"]
    old = invoke(*base, "--json", "--save", str(tmp_path / "old"), "--no-png")
    new = invoke(*base, "--format", "json", "--out", str(tmp_path / "new"), "--no-png")
    assert old.exit_code == new.exit_code == 0, old.output
    first, second = json.loads(old.stdout), json.loads(new.stdout)
    first.pop("seconds"), second.pop("seconds")
    assert first == second and first["steps"] == 5
    assert (tmp_path / "old" / "record.json").is_file()
    assert (tmp_path / "new" / "record.json").is_file()
    assert "--json is an old spelling of --format json" in old.stderr
    assert "--save is an old spelling of --out" in old.stderr
    assert "old spelling" not in new.stderr


def test_max_steps_is_the_loop_budget_and_env_steps_its_old_spelling() -> None:
    reply = json.dumps([{"actions": [2]}])
    base = ["run", "--agent", "feedback", "--actions", "lrf", "--backend", "scripted"]
    base += ["--llm-calls", "2"]
    base += ["--backend-opt", f"replies={reply}", "--backend-opt", "when_exhausted=repeat"]
    base += ["--no-png", "--format", "json"]
    for flag in ("--max-steps", "--env-steps"):
        result = invoke(*base, flag, "1")
        assert result.exit_code == 0, result.output
        budgets = json.loads(result.stdout)["budgets"]
        assert budgets["limits"]["env_steps"] == 1 and budgets["used"]["env_steps"] == 1
        assert budgets["stop_reason"] == "budget exhausted: env_steps"


def test_memory_export_and_sweep_take_out(tmp_path: Path) -> None:
    from escagent.memory import Memory

    db = tmp_path / "m.db"
    Memory.open(db, "default").store.close()
    for flag in ("--output", "--out"):
        target = tmp_path / f"{flag.strip('-')}.json"
        assert invoke("memory", "export", "--memory-db", str(db), flag, str(target)).exit_code == 0
    exported = [json.loads((tmp_path / f"{n}.json").read_text()) for n in ("output", "out")]
    for data in exported:
        data.pop("exported_at")
    assert exported[0] == exported[1]
    config = tmp_path / "c.yaml"
    config.write_text("name: c\nlevels: [lvl_1]\nagents: [random]\n", encoding="utf-8")
    shown = [
        invoke("sweep", str(config), flag, str(tmp_path / "s.sqlite"), "--dry-run").stdout
        for flag in ("--db", "--out")
    ]
    assert shown[0] == shown[1] and "s.sqlite" in shown[0]


# ----------------------------------------------------------------------------- values, typos


def test_key_value_settings_are_yaml_everywhere() -> None:
    assert parse_backend_opts(
        ["n_threads=1", "temperature=0.5", "stop=[a, b]", "model=qwen2.5:14b", "x=true"]
    ) == {"n_threads": 1, "temperature": 0.5, "stop": ["a", "b"], "model": "qwen2.5:14b", "x": True}
    assert parse_setting("seeds.count=2", "--set", "seeds.count=2") == ("seeds.count", 2)
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_setting("novalue", "--backend-opt", "n_threads=1")
    with pytest.raises(ValueError, match="not YAML"):
        parse_setting("k=[a", "--set", "seeds.count=2")


def test_a_typo_is_answered_with_the_nearest_new_spelling() -> None:
    result = invoke("run", "--agent", "random", "--levle", "lvl_1")
    assert result.exit_code == 2 and "did you mean --level?" in result.output
    typo = invoke("memory", "export", "--ot", "x.json")
    assert typo.exit_code == 2 and "--out" in typo.output
    fmt = invoke("prompt", "show", "--format", "jsn")
    assert fmt.exit_code == 2 and "json" in fmt.output
