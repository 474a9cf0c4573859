"""The thesis' matrix encoding as the replay of recorded runs needs it: immutable and incremental.

The thesis scored its runs on a list of rows, one per y, each a list of one string per x: ``''``
for an empty cell and for an open ButtonDoor, otherwise the colour name of the object drawn there
(``'purple'`` for a KeyCrate, ``'blue'`` for a closed ButtonDoor; a crate standing on a button
shows ``'orange'``), and ``'agent'`` at the agent's cell whatever lies under it.

The prompt-side encoder is :func:`escagent.thesis.encoding.matrix_cells` (:func:`thesis_matrix`
delegates to it). A replay of thousands of steps needs more: the grid *without* the agent, so that
a matrix is re-read from ``grid_text()`` only when a step changed the grid and the agent is
overlaid per state, plus a colour -> positions index. The tests check that both give the same
matrix after every step of the thesis' recorded runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from escagent import vocab

if TYPE_CHECKING:
    from escagent.env import EscGridEnv

Pos = tuple[int, int]
#: An immutable thesis matrix: rows (y) of cells (x).
Matrix = tuple[tuple[str, ...], ...]

AGENT = "agent"
EMPTY = ""

#: Letter of :meth:`EscGridEnv.grid_text` -> the thesis' cell string.
THESIS_CELL: dict[str, str] = {
    **vocab.COLOUR_OF_LETTER,
    vocab.EMPTY_LETTER: EMPTY,
    vocab.BY_KIND["open_button_door"].letter: EMPTY,
}


def base_matrix(grid_text: str) -> Matrix:
    """The matrix of a grid without the agent (one row per line of ``grid_text``)."""
    try:
        return tuple(tuple(THESIS_CELL[ch] for ch in row) for row in grid_text.split("\n"))
    except KeyError as err:
        raise ValueError(f"unknown grid letter {err.args[0]!r} in grid_text") from None


def with_agent(matrix: Matrix, agent_pos: Pos) -> Matrix:
    """``matrix`` with ``'agent'`` written at ``agent_pos`` (x, y); only that row is copied."""
    x, y = agent_pos
    row = list(matrix[y])
    row[x] = AGENT
    return (*matrix[:y], tuple(row), *matrix[y + 1 :])


def encode(grid_text: str, agent_pos: Pos) -> Matrix:
    """The thesis matrix of a grid (letters as ``grid_text`` gives them) with the agent at
    ``agent_pos``."""
    return with_agent(base_matrix(grid_text), agent_pos)


def agent_xy(env: EscGridEnv) -> Pos:
    """The agent's cell as a plain ``(x, y)`` tuple of ints."""
    x, y = env.agent_pos
    return int(x), int(y)


def thesis_matrix(env: EscGridEnv) -> list[list[str]]:
    """The thesis matrix of an environment's current state as the list the thesis printed
    (``str()`` of it is the prompt text); the prompt-side encoder's result."""
    from escagent.thesis.encoding import matrix_cells

    return matrix_cells(env)


def cells_of(matrix: Matrix, value: str) -> list[Pos]:
    """Positions (x, y) holding ``value``, row by row (y, then x), as the thesis listed them."""
    return [(x, y) for y, row in enumerate(matrix) for x, v in enumerate(row) if v == value]


def index_of(matrix: Matrix) -> dict[str, tuple[Pos, ...]]:
    """Every cell string of a matrix -> its positions in :func:`cells_of` order (built once per
    grid so that the replay's checks do not rescan 484 cells per state)."""
    found: dict[str, list[Pos]] = {}
    for y, row in enumerate(matrix):
        for x, v in enumerate(row):
            found.setdefault(v, []).append((x, y))
    return {v: tuple(ps) for v, ps in found.items()}


def values_of(matrix: Matrix) -> set[str]:
    """Every distinct cell string of a matrix (``''`` and ``'agent'`` included)."""
    return {v for row in matrix for v in row}
