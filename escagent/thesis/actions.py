"""The thesis' action spaces and its conversion between them.

Models answer in absolute moves (UDLR codes, the thesis' system message: 0 RIGHT, 1 DOWN, 2 LEFT,
3 UP); EscGridEnv acts with 0 turn left, 1 turn right, 2 forward. The thesis converts each code by
the turn it needs from the agent's current direction (directions share the codes: 0 right, 1 down,
2 left, 3 up):

* already facing that way: forward ``[2]``;
* a quarter turn clockwise: ``[1, 2]``; counter-clockwise: ``[0, 2]``;
* a half turn: right, right, forward ``[1, 1, 2]``.

:func:`lrf_to_udlr` inverts it (every converted sequence parses back uniquely), which lets the
thesis' recorded action lists be checked against the rule.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

UDLR_NAMES: dict[int, str] = {0: "RIGHT", 1: "DOWN", 2: "LEFT", 3: "UP"}
TURN_LEFT, TURN_RIGHT, FORWARD = 0, 1, 2

#: Clockwise quarter turns needed ((wanted - facing) % 4) -> the actions that make the move.
_TURNS: dict[int, tuple[int, ...]] = {
    0: (FORWARD,),
    1: (TURN_RIGHT, FORWARD),
    2: (TURN_RIGHT, TURN_RIGHT, FORWARD),
    3: (TURN_LEFT, FORWARD),
}
_CHUNKS: dict[tuple[int, ...], int] = {chunk: turns for turns, chunk in _TURNS.items()}


def is_udlr(code: object) -> bool:
    """Whether ``code`` is one of the four UDLR codes (booleans are not)."""
    return isinstance(code, int) and not isinstance(code, bool) and code in UDLR_NAMES


def udlr_step(code: int, facing: int) -> tuple[int, ...]:
    """The turn/forward actions that move one cell in direction ``code`` from ``facing``."""
    if not is_udlr(code):
        raise ValueError(f"UDLR code must be 0 RIGHT, 1 DOWN, 2 LEFT or 3 UP, got {code!r}")
    return _TURNS[(code - facing) % 4]


def udlr_to_lrf(codes: Iterable[int], start_dir: int) -> list[int]:
    """Convert UDLR codes to turn-left/turn-right/forward actions, starting facing ``start_dir``."""
    facing = start_dir % 4
    out: list[int] = []
    for code in codes:
        out.extend(udlr_step(code, facing))
        facing = code
    return out


def lrf_to_udlr(actions: Sequence[int], start_dir: int) -> list[int]:
    """Invert :func:`udlr_to_lrf`; raise ValueError when ``actions`` is not such a conversion."""
    facing = start_dir % 4
    out: list[int] = []
    i = 0
    while i < len(actions):
        for size in (1, 2, 3):
            turns = _CHUNKS.get(tuple(actions[i : i + size]))
            if turns is not None:
                break
        else:
            raise ValueError(
                f"actions {list(actions[i : i + 3])} at index {i} are not the conversion of a UDLR "
                "code (expected [2], [1, 2], [0, 2] or [1, 1, 2])"
            )
        facing = (facing + turns) % 4
        out.append(facing)
        i += size
    return out
