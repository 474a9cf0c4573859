"""`levels show` prints a level file that loads as it is; the agent may be drawn in the grid; no
level silently starts at a default cell; any grid size loads."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.env import make
from escagent.levels import LevelError, builtin_names, load_level, parse_level
from typer.testing import CliRunner

from escagent.cli import app

TINY = "name: tiny\n{header}grid:\nwwwww\nw{row}w\nwwwww\n"


def _show(*args: str) -> str:
    result = CliRunner().invoke(app, ["levels", "show", "--level", *args])
    assert result.exit_code == 0, result.output
    return result.stdout


@pytest.mark.parametrize("name", builtin_names())
def test_every_shown_builtin_level_loads_back_as_the_same_start_state(
    name: str, tmp_path: Path
) -> None:
    path = tmp_path / f"{name}.level"
    path.write_text(_show(name, "--seed", "2"), encoding="utf-8")
    shown, original = load_level(path), load_level(name)
    assert (shown.start, shown.direction) == (original.start, original.direction)
    a, b = make(original), make(shown)
    a.reset(seed=2)
    b.reset(seed=2)
    assert a.ascii() == b.ascii()  # the same cells, agent and (drawn) goal
    assert shown.random_goal is None  # a *_rand level's goal is fixed where seed 2 drew it


def test_the_agent_drawn_in_the_grid_is_the_start_and_direction() -> None:
    level = parse_level(TINY.format(header="", row="g.v"))
    assert level.start == (3, 1) and level.direction == 1
    assert level.grid[1] == "wg..w"
    assert "start:" not in level.to_text(agent_in_grid=True)
    assert parse_level(level.to_text(agent_in_grid=True)) == level
    assert parse_level(level.to_text()) == level


@pytest.mark.parametrize(
    ("header", "row", "message"),
    [
        ("", "g..", "no start: give 'start: x, y'"),
        ("", ">g<", "the agent is drawn 2 times"),
        ("start: 1, 1\n", "g.>", r"start \(1, 1\) disagrees with the agent drawn"),
        ("direction: up\n", "g.>", "direction 3 disagrees"),
    ],
)
def test_start_problems_are_clear_errors(header: str, row: str, message: str) -> None:
    with pytest.raises(LevelError, match=message):
        parse_level(TINY.format(header=header, row=row))


def test_any_size_loads_and_plays(tmp_path: Path) -> None:
    rows = ["w" * 12] + ["w" + "." * 10 + "w" for _ in range(10)] + ["w" * 12]
    rows[5] = "w>........gw"
    path = tmp_path / "twelve.level"
    path.write_text("name: twelve\ngrid:\n" + "\n".join(rows) + "\n", encoding="utf-8")
    env = make(load_level(path))
    env.reset(seed=0)
    assert (env.width, env.height) == (12, 12)
    terminated = False
    for _ in range(9):
        _, _, terminated, _, _ = env.step(2)
    assert terminated
