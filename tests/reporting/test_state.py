"""The state description: exact (the cell lines parse back to the grid), deterministic, in colour
terms by default and object names on request, with the agent's neighbours spelled out."""

from __future__ import annotations

import random

import pytest
from escagent.env import EscGridEnv, make
from escagent.levels import builtin_names, parse_level

from escagent.reporting import (
    COORDINATE_NOTE,
    describe_state,
    groups,
    parse_groups,
    snapshot,
    snapshot_from_level,
)
from escagent.types import Snapshot

from .helpers import play, tiny_env


@pytest.mark.parametrize("name", builtin_names())
def test_description_of_every_builtin_level_is_lossless(name: str) -> None:
    env = make(name)
    env.reset(seed=0)
    snap = snapshot(env)
    for mode in ("colours", "names"):
        text = describe_state(env, mode)
        assert parse_groups(text, mode) == groups(snap)
        assert describe_state(snap, mode) == text


def _random_level(rng: random.Random) -> EscGridEnv:
    w, h = rng.randint(3, 26), rng.randint(3, 26)
    letters = "wcKpdDktf"
    grid = [["." for _ in range(w)] for _ in range(h)]
    for _ in range(rng.randint(0, 6)):  # blocks, borders and lines of one letter, with holes
        ch = rng.choice(letters)
        x0, y0 = rng.randrange(w), rng.randrange(h)
        x1, y1 = rng.randint(x0, w - 1), rng.randint(y0, h - 1)
        border = rng.random() < 0.5
        for x in range(x0, x1 + 1):
            for y in range(y0, y1 + 1):
                if border and x not in (x0, x1) and y not in (y0, y1):
                    continue
                if rng.random() < 0.9:
                    grid[y][x] = ch
    for _ in range(rng.randint(0, 30)):
        grid[rng.randrange(h)][rng.randrange(w)] = rng.choice(letters)
    cells = [(x, y) for y in range(h) for x in range(w)]
    sx, sy = rng.choice(cells)
    grid[sy][sx] = rng.choice("..fpD")
    gx, gy = rng.choice([c for c in cells if c != (sx, sy)])
    grid[gy][gx] = "g"
    text = "\n".join(
        [
            "name: random",
            f"start: {sx}, {sy}",
            f"direction: {rng.randrange(4)}",
            "grid:",
            *("".join(r) for r in grid),
        ]
    )
    env = EscGridEnv(parse_level(text + "\n"))
    env.reset(seed=0)
    return env


def test_description_of_random_custom_levels_is_lossless() -> None:
    rng = random.Random(2025)
    for _ in range(40):
        env = _random_level(rng)
        for _ in range(rng.randint(0, 30)):  # also after some random play
            _, _, done, _, _ = env.step(rng.randrange(3))
            if done:
                break
        snap = snapshot(env)
        for mode in ("colours", "names"):
            text = describe_state(snap, mode)
            assert parse_groups(text, mode) == groups(snap), text


def test_lvl_1_reads_naturally() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    assert describe_state(env) == "\n".join(
        [
            COORDINATE_NOTE,
            "The grid is 22 columns by 22 rows (x from 0 to 21, y from 0 to 21).",
            "You are at (5,8), facing right (drawn as a red arrow).",
            "You carry nothing.",
            "Around you: right (ahead) at (6,8): empty; up (on your left) at (5,7): empty; down"
            " (on your right) at (5,9): empty; left (behind you) at (4,8): empty.",
            'Non-empty cells by colour (ranges "A to B" include both ends):',
            "- green cell (1): (19,8).",
            "- brown cells (51): the border of the rectangle from (3,5) to (18,16), except (18,8).",
            "Every other cell is empty.",
        ]
    )


def test_names_mode_reveals_objects_and_colour_mode_does_not() -> None:
    env = make("lvl_13b")
    env.reset(seed=0)
    colours = describe_state(env)
    names = describe_state(env, "names")
    for word in ("crate", "button", "key", "door", "false wall", "goal"):
        assert word not in colours
    assert "- orange crates (23): the border of the rectangle from (11,10) to (15,14)" in names
    assert "- brown false walls (49):" in names
    assert "- closed blue door (1): (17,8)." in names
    assert "- cyan key doors (5):" in names
    assert "- orange cells (23):" in colours


def test_neighbours_edge_carrying_and_standing_on() -> None:
    env = tiny_env(["f.k", "...", "..g"], start=(0, 0), direction="up")
    text = describe_state(env, coordinates_note=False)
    assert COORDINATE_NOTE not in text
    assert "You stand on a brown cell." in text
    assert (
        "Around you: up (ahead): outside the grid; left (on your left): outside the grid; right"
        " (on your right) at (1,0): empty; down (behind you) at (0,1): empty." in text
    )
    play(env, "RFF")  # face right, walk to (1,0), walk into the yellow cell at (2,0)
    text = describe_state(env)
    assert "You are at (2,0), facing right (drawn as a purple arrow)." in text
    assert "You carry a yellow object." in text
    assert "You carry a yellow key." in describe_state(env, "names")
    assert "- yellow" not in text  # the key left the grid


def test_open_doors_and_hidden_cells() -> None:
    env = tiny_env(["...d", ".cp.", "...g"], start=(0, 1))
    play(env, "F")
    text = describe_state(env)
    assert "- hollow blue cell (1): (3,0)." in text
    assert "Hidden: a pink cell lies under the orange cell at (2,1)." in text
    names = describe_state(env, "names")
    assert "- open blue door (1): (3,0)." in names
    assert "Hidden: a pink button lies under the orange crate at (2,1)." in names


def test_snapshot_from_level_matches_the_environment() -> None:
    env = make("lvl_9")
    env.reset(seed=0)
    assert snapshot_from_level(env.level) == snapshot(env)
    rand = make("lvl_9_rand")
    rand.reset(seed=0)
    assert snapshot_from_level(rand.level, rand.goal_pos) == snapshot(rand)


def test_empty_grid_and_bad_mode() -> None:
    snap = Snapshot(3, 3, {}, (1, 1), 0)
    assert "Every cell is empty." in describe_state(snap)
    with pytest.raises(ValueError, match="unknown reporter mode 'nouns'"):
        describe_state(snap, "nouns")  # type: ignore[arg-type]
