"""The state description: where the agent is, what it carries, every non-empty cell grouped by
colour (compressed into shapes, exactly), and what is next to the agent.

It is our own general description (any level, any size), not the thesis' ring-specific text.
Colour terms by default; ``mode="names"`` names the objects instead (an ablation switch).
"""

from __future__ import annotations

from collections import defaultdict
from typing import TYPE_CHECKING

from escagent import vocab
from escagent.types import Pos, Snapshot

from . import terms as t
from .shapes import describe_cells, parse_cells

if TYPE_CHECKING:
    from escagent.env import EscGridEnv
    from escagent.levels import Level

#: Relative neighbours of the agent: (word, turn offset from its facing).
_AROUND: tuple[tuple[str, int], ...] = (
    ("ahead", 0),
    ("on your left", -1),
    ("on your right", 1),
    ("behind you", 2),
)
GROUPS_HEADER = 'Non-empty cells by colour (ranges "A to B" include both ends):'
NAMES_GROUPS_HEADER = 'Non-empty cells by object (ranges "A to B" include both ends):'


def snapshot(env: EscGridEnv) -> Snapshot:
    """Read what an agent perceives from a live environment (after ``reset``)."""
    from escagent.env.objects import Crate, kind_of

    cells: dict[Pos, str] = {}
    covered: dict[Pos, str] = {}
    for y in range(env.height):
        for x in range(env.width):
            obj = env.grid.get(x, y)
            kind = kind_of(obj)
            if kind is None:
                continue
            cells[(x, y)] = kind
            if isinstance(obj, Crate) and obj.under is not None:
                under = kind_of(obj.under)
                if under is not None:
                    covered[(x, y)] = under
    carrying = kind_of(env.carrying) if env.carrying is not None else None
    pos = (int(env.agent_pos[0]), int(env.agent_pos[1]))
    return Snapshot(env.width, env.height, cells, pos, int(env.agent_dir), carrying, covered)


def snapshot_from_level(level: Level, goal_pos: Pos | None = None) -> Snapshot:
    """The start state of a level without building an environment (``goal_pos`` places the
    goal of a ``*_rand`` level)."""
    cells = {
        (x, y): vocab.BY_LETTER[ch].kind
        for y, row in enumerate(level.grid)
        for x, ch in enumerate(row)
        if ch != vocab.EMPTY_LETTER
    }
    if goal_pos is not None:
        cells[goal_pos] = "goal"
    return Snapshot(level.width, level.height, cells, level.start, level.direction)


def as_snapshot(state: Snapshot | EscGridEnv) -> Snapshot:
    """Accept either a Snapshot or a live environment."""
    return state if isinstance(state, Snapshot) else snapshot(state)


def groups(snap: Snapshot) -> dict[str, set[Pos]]:
    """Cells by kind, in :data:`terms.KIND_ORDER` (kinds absent from the grid are left out)."""
    by_kind: dict[str, set[Pos]] = defaultdict(set)
    for pos, kind in snap.cells.items():
        by_kind[kind].add(pos)
    return {k: by_kind[k] for k in t.KIND_ORDER if k in by_kind}


def cell_phrase(snap: Snapshot, pos: Pos, mode: t.ReportMode) -> str:
    """ "empty", "an orange cell", or "outside the grid" for one position."""
    if not snap.in_grid(pos):
        return "outside the grid"
    kind = snap.cells.get(pos)
    return "empty" if kind is None else t.a(kind, mode)


def agent_sentences(snap: Snapshot, mode: t.ReportMode) -> list[str]:
    """Position, facing, appearance, carried object and the cell under the agent."""
    colour = vocab.AGENT_CARRYING_COLOUR if snap.carrying else vocab.AGENT_COLOUR
    facing = t.DIRECTIONS[snap.agent_dir]
    lines = [
        f"You are at {t.fmt_pos(snap.agent_pos)}, facing {facing} (drawn as a {colour} arrow)."
    ]
    if snap.carrying is None:
        lines.append("You carry nothing.")
    else:
        lines.append(f"You carry {t.carried_phrase(snap.carrying, mode)}.")
    under = snap.cells.get(snap.agent_pos)
    if under is not None:
        lines.append(f"You stand on {t.a(under, mode)}.")
    return lines


def around_sentence(snap: Snapshot, mode: t.ReportMode) -> str:
    """The four neighbours: absolute side first (unambiguous), the side relative to the agent's
    facing in brackets, e.g. "down (ahead) at (13,17): an orange cell"."""
    x, y = snap.agent_pos
    parts = []
    for word, offset in _AROUND:
        d = (snap.agent_dir + offset) % 4
        dx, dy = vocab.DIRECTION_VECTORS[d]
        pos = (x + dx, y + dy)
        where = f" at {t.fmt_pos(pos)}" if snap.in_grid(pos) else ""
        parts.append(f"{t.DIRECTIONS[d]} ({word}){where}: {cell_phrase(snap, pos, mode)}")
    return "Around you: " + "; ".join(parts) + "."


def group_line(kind: str, cells: set[Pos], mode: t.ReportMode) -> str:
    """One line of the cell list: "- brown cells (51): the border of the rectangle ...".

    :func:`parse_groups` reads these lines back."""
    label = t.noun(kind, mode, plural=len(cells) != 1)
    return f"- {label} ({len(cells)}): {describe_cells(cells)}."


def covered_sentence(snap: Snapshot, mode: t.ReportMode) -> str | None:
    """What crates hide (the agent saw them slide onto it), or None."""
    if not snap.covered:
        return None
    items = [
        f"{t.a(kind, mode)} lies under {t.the(snap.cells[pos], mode)} at {t.fmt_pos(pos)}"
        for pos, kind in sorted(snap.covered.items(), key=lambda kv: (kv[0][1], kv[0][0]))
    ]
    return "Hidden: " + "; ".join(items) + "."


def describe_state(
    state: Snapshot | EscGridEnv, mode: t.ReportMode = "colours", coordinates_note: bool = True
) -> str:
    """The full state description a planner reads (deterministic: same state, same text).

    Args:
        state: a live environment or a :class:`~escagent.types.Snapshot`.
        mode: ``"colours"`` (what the agent sees) or ``"names"`` (object names, ablation).
        coordinates_note: start with the sentence that explains (x,y) and the directions; turn it
            off when the prompt already says it once.
    """
    mode = t.check_mode(mode)
    snap = as_snapshot(state)
    lines: list[str] = []
    if coordinates_note:
        lines.append(t.COORDINATE_NOTE)
    lines.append(
        f"The grid is {snap.width} columns by {snap.height} rows (x from 0 to {snap.width - 1}, "
        f"y from 0 to {snap.height - 1})."
    )
    lines += agent_sentences(snap, mode)
    lines.append(around_sentence(snap, mode))
    grouped = groups(snap)
    if grouped:
        lines.append(GROUPS_HEADER if mode == "colours" else NAMES_GROUPS_HEADER)
        lines += [group_line(kind, cells, mode) for kind, cells in grouped.items()]
        lines.append("Every other cell is empty.")
    else:
        lines.append("Every cell is empty.")
    hidden = covered_sentence(snap, mode)
    if hidden:
        lines.append(hidden)
    return "\n".join(lines)


def parse_groups(text: str, mode: t.ReportMode = "colours") -> dict[str, set[Pos]]:
    """Read the cell lines of :func:`describe_state` back into {kind: cells}: the inverse the
    losslessness tests use. Raises ValueError when a line's count disagrees with its cells."""
    label_to_kind = {}
    for kind in t.TERMS:
        for plural in (False, True):
            label_to_kind[t.noun(kind, mode, plural)] = kind
    out: dict[str, set[Pos]] = {}
    for line in text.splitlines():
        if not line.startswith("- "):
            continue
        head, _, body = line[2:].partition(": ")
        label, _, count = head.rpartition(" (")
        kind = label_to_kind[label]
        cells = parse_cells(body)
        if len(cells) != int(count.rstrip(")")):
            raise ValueError(f"line says {count.rstrip(')')} cells but lists {len(cells)}: {line}")
        out[kind] = cells
    return out
