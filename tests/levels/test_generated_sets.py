"""The shipped generated test sets: loadable by reference everywhere, frozen, held out."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest
from escagent.levels import LevelError, load_level
from escagent.levels.generate import signature, split_of, thesis_signatures
from escagent.levels.generated import (
    expand_levels,
    is_set_reference,
    manifest,
    set_members,
    shipped_sets,
)
from typer.testing import CliRunner

from escagent.cli import app
from escagent.experiments.config import parse_config
from escagent.planning.oracle import solve_level


def test_every_set_is_a_frozen_held_out_test_set() -> None:
    sets = shipped_sets()
    assert len(sets) >= 5
    for name in sets:
        refs = set_members(name)
        assert 20 <= len(refs) <= 50, name
        info = manifest(name)
        assert info["split"] == "test" and info["levels"] == len(refs)
        for ref in refs:
            level = load_level(ref)
            assert level.name == ref  # the name recorded in episodes loads again
            assert level.optimal_steps is not None
            assert [d.value for d in level.discoveries] == info["mechanics"]
            assert split_of(level.grid) == "test"
            assert signature(level.grid) not in thesis_signatures()
        assert info["optimal_steps"] == [load_level(r).optimal_steps for r in refs]


def test_recorded_optima_are_the_oracles() -> None:
    for name in shipped_sets():
        for ref in set_members(name)[:3]:
            level = load_level(ref)
            plan = solve_level(level)
            assert plan.optimal and plan.steps == level.optimal_steps, ref


def test_recorded_command_reproduces_a_set(tmp_path: Path) -> None:
    name = "test-false_wall"
    args = shlex.split(manifest(name)["command"])[1:]
    args[args.index("--out") + 1] = str(tmp_path / name)
    assert CliRunner().invoke(app, args).exit_code == 0
    shipped = [load_level(r).to_text() for r in set_members(name)]
    again = [p.read_text() for p in sorted((tmp_path / name).glob("*.level"))]
    assert again == shipped


def test_references_and_their_errors() -> None:
    assert load_level("generated:test-crate_button/7") == load_level(
        "generated:test-crate_button/007"
    )
    assert is_set_reference("generated:test-crate_button")
    assert not is_set_reference("generated:test-crate_button/007")
    assert expand_levels(["lvl_1", "generated:test-false_wall"])[:2] == [
        "lvl_1",
        "generated:test-false_wall/000",
    ]
    with pytest.raises(LevelError, match="shipped sets: "):
        load_level("generated:no-such-set/000")
    with pytest.raises(LevelError, match="has no level '999'"):
        load_level("generated:test-crate_button/999")
    with pytest.raises(LevelError, match="names the whole set"):
        load_level("generated:test-crate_button")


def test_a_set_is_a_sweep_axis() -> None:
    data = {
        "name": "gen",
        "levels": ["generated:test-false_wall", "lvl_1"],
        "seeds": [0],
        "agents": [{"name": "random"}],
    }
    config = parse_config(data)
    assert len(config.levels) == len(set_members("test-false_wall")) + 1
    bad = {**data, "levels": ["generated:test-false_wall/999"]}
    with pytest.raises(ValueError, match="has no level"):
        parse_config(bad)


def test_run_and_show_accept_a_generated_reference() -> None:
    ref = "generated:test-key_keydoor/003"
    shown = CliRunner().invoke(app, ["levels", "show", "--level", ref])
    assert shown.exit_code == 0 and ref in shown.output
    run = CliRunner().invoke(app, ["run", "--agent", "oracle", "--level", ref, "--format", "json"])
    assert run.exit_code == 0, run.output
    assert '"completed": true' in run.output
