"""The fixed action sequence of every built-in level's golden report.

Written as tokens: ``F3`` = move forward three times, ``L`` / ``R2`` = turn left once / right twice.
Each sequence makes its level show its mechanism (crossing brown cells, pushing a crate onto the
button, picking up keys, making and duplicating key crates, bumping into walls and the grid's edge).
The ``*_rand`` levels draw their goal at (19,14) with seed 0, so their sequences end there.
"""

from __future__ import annotations

ACTION_CODES = {"L": 0, "R": 1, "F": 2}

SEQUENCES: dict[str, str] = {
    "lvl_1": "F14",
    "lvl_1_rand": "F17 R F6 R F2",
    "lvl_2": "F13 R F5 L F",
    "lvl_2_rand": "F13 R F6 L F",
    "lvl_3": "F6 R F L F8",
    "lvl_3_rand": "F6 R F L F8 R F5",
    "lvl_4": "F3 R F3 L F",
    "lvl_4_rand": "F3 R F3 L F",
    "lvl_5": "F14",
    "lvl_5_rand": "F14 R F6",
    "lvl_5b": "F14 R F",
    "lvl_5c": "F14 R F2",
    "lvl_5d": "F14 R F3",
    "lvl_5e": "F14 R F4",
    "lvl_6": "F13 L2 F8 L F4 L2 F4 R F10",
    "lvl_6_rand": "F13 L2 F8 L F4 L2 F4 R F10 R F6",
    "lvl_7": "F8 L2 F4 L F6",
    "lvl_7_rand": "F8 L2 F4 L F6",
    "lvl_8": "F3 R F6",
    "lvl_8_rand": "F3 R F6",
    "lvl_9": "F9 R F9 L F4 L F8",
    "lvl_9_rand": "F9 R F9 L F4 L F8",
    "lvl_10": "L F3 R F4 R F4",
    "lvl_10_rand": "L F3 R F4 R F4",
    "lvl_11": "L F3 R F8 R F11",
    "lvl_12": "R F L F12",
    "lvl_13a": "F9 L2 F7 L F3",
    "lvl_13b": "F2 R F5",
}


def expand(sequence: str) -> list[int]:
    """``"F3 R"`` -> ``[2, 2, 2, 1]``."""
    actions: list[int] = []
    for token in sequence.split():
        count = int(token[1:]) if len(token) > 1 else 1
        actions += [ACTION_CODES[token[0]]] * count
    return actions
