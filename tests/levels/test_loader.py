"""Level files: built-ins match the thesis layouts; broken files report every problem precisely."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.env import make
from escagent.levels import Discovery, LevelError, builtin_names, load_level, parse_level


def _reference_layouts(reference: Path) -> dict[str, list[str]]:
    layouts: dict[str, list[str]] = {}
    name = None
    for line in (reference / "levels.txt").read_text().splitlines():
        if line.startswith("level "):
            name = line.split()[1]
            layouts[name] = []
        elif name and line and not line.startswith("#"):
            layouts[name].append(line)
    return layouts


def test_builtin_levels_are_the_thesis_layouts(reference: Path) -> None:
    layouts = _reference_layouts(reference)
    assert sorted(layouts) == sorted(builtin_names())
    for name, rows in layouts.items():
        level = load_level(name)
        assert list(level.grid) == rows, name
        assert level.start == (5, 8) and level.direction == 0 and level.max_steps == 1000
        assert (level.random_goal is not None) == name.endswith("_rand")


def test_intended_discoveries_of_the_evaluated_levels() -> None:
    expected = {
        "lvl_1": {Discovery.FALSE_WALL},
        "lvl_3": {Discovery.CRATE_BUTTON},
        "lvl_5": {Discovery.KEY_KEYDOOR},
        "lvl_9": {Discovery.CRATE_BUTTON, Discovery.KEY_KEYDOOR},
        "lvl_11": {Discovery.FALSE_WALL, Discovery.CRATE_BUTTON},
        "lvl_12": {Discovery.KEYCRATE_CREATION, Discovery.KEYCRATE_DUPLICATION},
    }
    for name, discoveries in expected.items():
        assert set(load_level(name).discoveries) == discoveries


def test_round_trip_through_text() -> None:
    for name in builtin_names():
        level = load_level(name)
        again = parse_level(level.to_text(), source=name)
        assert again.model_dump(exclude={"source"}) == level.model_dump(exclude={"source"})


def test_user_level_file_loads_by_path(tmp_path: Path) -> None:
    path = tmp_path / "mine.level"
    path.write_text("name: mine\nstart: 1, 1\ngrid:\nwwwww\nw..gw\nwwwww\n")
    env = make(path)
    env.reset(seed=0)
    env.step(2)
    _, _, terminated, _, _ = env.step(2)
    assert terminated and env.level.name == "mine"


def test_every_problem_is_reported_with_line_and_column() -> None:
    text = (
        "name: broken\n"  # 1
        "start: 1, 1\n"  # 2
        "colour: red\n"  # 3
        "max_steps: -4\n"  # 4
        "grid:\n"  # 5
        "w.x..\n"  # 6
        "w..\n"  # 7
        "wwwww\n"  # 8
    )
    with pytest.raises(LevelError) as info:
        parse_level(text, source="broken.level")
    problems = "\n".join(info.value.problems)
    assert "broken.level:3:1: unknown key 'colour'" in problems
    assert "broken.level:4:" in problems and "positive integer" in problems
    assert "broken.level:6:3: unknown letter 'x'" in problems
    assert "broken.level:7:4: ragged row" in problems
    assert "no goal" in problems
    assert "Fix the file" in str(info.value)


def test_start_inside_a_wall_or_outside_the_grid() -> None:
    with pytest.raises(LevelError, match=r"start \(0, 0\) is inside a wall"):
        parse_level("name: a\nstart: 0, 0\ngrid:\nw..\n..g\n...\n")
    with pytest.raises(LevelError, match=r"start \(9, 9\) is outside"):
        parse_level("name: a\nstart: 9, 9\ngrid:\n...\n..g\n...\n")


def test_unknown_level_name_lists_the_builtins() -> None:
    with pytest.raises(LevelError, match="built-in levels: lvl_1, lvl_1_rand"):
        load_level("lvl_99")
