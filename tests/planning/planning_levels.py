"""Small random levels for the simulator and oracle tests: dense in objects, so that random action
sequences meet every rule (pushes onto buttons and doors, key crates, duplication, carried keys)."""

from __future__ import annotations

import random

from escagent.levels import Level, parse_level

#: Interior letters and their weights: mostly floor, many objects.
_LETTERS = ".....cccKppdDkktfw"


def random_level(rng: random.Random, width: int = 7, height: int = 6, name: str = "rand") -> Level:
    """A walled level with a random interior, the start on floor at (1, 1), and one goal."""
    rows = [["w"] * width for _ in range(height)]
    for y in range(1, height - 1):
        for x in range(1, width - 1):
            rows[y][x] = rng.choice(_LETTERS)
    rows[1][1] = "."
    gx, gy = rng.randrange(2, width - 1), rng.randrange(1, height - 1)
    rows[gy][gx] = "g"
    grid = "\n".join("".join(r) for r in rows)
    text = (
        f"name: {name}\nstart: 1, 1\ndirection: {rng.choice(['right', 'down'])}\n"
        f"max_steps: 400\ngrid:\n{grid}\n"
    )
    return parse_level(text)


def level_from_rows(rows: list[str], start: str = "1, 1", direction: str = "right") -> Level:
    """A level from grid rows (the tests' hand-made layouts)."""
    text = f"name: custom\nstart: {start}\ndirection: {direction}\ngrid:\n" + "\n".join(rows)
    return parse_level(text + "\n")
