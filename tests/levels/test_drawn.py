"""Names of generator draws (``generated:<mechanics>@<WxH>/<seed>``): every EscGrid-Gen-v0 level
has one, and it loads the same level back wherever a level is accepted."""

from __future__ import annotations

import pytest
from escagent.env.generated import GeneratedEscGridEnv
from escagent.levels import LevelError, load_level
from escagent.levels.drawn import distribution_name, parse_distribution, reference
from escagent.levels.generate import Spec, generate, parse_mechanics
from escagent.levels.generated import expand_levels
from typer.testing import CliRunner

from escagent.cli import app


def test_an_environments_level_loads_back_by_its_name() -> None:
    env = GeneratedEscGridEnv("crate_button,key_keydoor", "10x10")
    _, info = env.reset(seed=3)
    name = info["level"]
    assert name.startswith("generated:crate_button+key_keydoor@10x10/")
    again = load_level(name)
    assert again.name == name and again.to_text() == env.level.to_text()
    # the level is the generator's first verified level from that seed
    seed = int(name.rsplit("/", 1)[1])
    first = generate(Spec(parse_mechanics("crate_button,key_keydoor"), 10, 10), 1, seed).levels[0]
    assert again.grid == first.grid and again.optimal_steps == first.optimal_steps


def test_options_other_than_the_defaults_are_in_the_name() -> None:
    spec = Spec(
        parse_mechanics("key_keydoor"), 10, 8, split="test", min_steps=12, distractors=False
    )
    text = distribution_name(spec)
    assert text == "key_keydoor@10x8,split=test,min_steps=12,distractors=no"
    assert parse_distribution(text) == spec
    env = GeneratedEscGridEnv("key_keydoor", "10x8", split="test", min_steps=12)
    name = env.reset(seed=0)[1]["level"]
    assert name.startswith("generated:key_keydoor@10x8,split=test,min_steps=12/")
    assert load_level(name).to_text() == env.level.to_text()
    assert reference(Spec(parse_mechanics("false_wall"), 12, 12), 7) == (
        "generated:false_wall@12x12/7"
    )


def test_levels_show_prints_a_drawn_level_that_loads_as_a_file(tmp_path) -> None:
    result = CliRunner().invoke(
        app, ["levels", "show", "--level", "generated:false_wall@9x9/4", "--source"]
    )
    assert result.exit_code == 0, result.output
    path = tmp_path / "drawn.level"
    path.write_text(result.output, encoding="utf-8")
    assert load_level(path).grid == load_level("generated:false_wall@9x9/4").grid


@pytest.mark.parametrize(
    ("ref", "message"),
    [
        ("generated:false_wall@12x12", "names a distribution, not one level"),
        ("generated:teleport@12x12/1", "unknown mechanics"),
        ("generated:false_wall@12x99/1", "outside 8..22"),
        ("generated:false_wall@12x12,split=dev/1", "split 'dev'"),
        ("generated:false_wall@12x12,colour=red/1", "expected one of split=..."),
        ("generated:false_wall@12x12,min_steps=x/1", "expected a whole number"),
    ],
)
def test_bad_names_say_what_a_name_looks_like(ref: str, message: str) -> None:
    with pytest.raises(LevelError, match=message):
        load_level(ref)


def test_a_distribution_in_a_list_of_levels_is_refused_with_the_way_out() -> None:
    with pytest.raises(LevelError, match="generator distribution"):
        expand_levels(["generated:false_wall@12x12"])
    assert expand_levels(["generated:false_wall@12x12/3"]) == ["generated:false_wall@12x12/3"]


def test_levels_list_tables_the_shipped_sets() -> None:
    result = CliRunner().invoke(app, ["levels", "list"], env={"COLUMNS": "250"})
    assert result.exit_code == 0, result.output
    assert "lvl_12" in result.output
    row = next(line for line in result.output.splitlines() if "test-key_keydoor " in line)
    assert "generated:test-key_keydoor" in row and " 30 " in row and "12x12" in row
    assert "escagent levels generate --mechanics key_keydoor" in result.output


def test_the_draw_loader_is_named_not_imported() -> None:
    """The loader (layer 1) names the generator's draw loader (layer 6); the name must resolve."""
    import importlib

    from escagent.levels import drawn
    from escagent.levels.generated import DRAW_LOADER

    module, _, function = DRAW_LOADER.partition(":")
    assert getattr(importlib.import_module(module), function) is drawn.load_drawn
