"""Lossless compression of a set of grid cells into rectangles' borders, filled rectangles, lines
and single cells, and the parser that expands the text back.

Why: a level lists dozens of same-coloured cells; "the border of the rectangle from (3,5) to
(18,16), except (18,8)" is what a reader needs, not 63 coordinates. The compression is exact: every
shape's cells minus its exceptions belong to the set, every exception lies outside it, and the
shapes and single cells together cover it. :func:`parse_cells` turns the text back into the cell
set, which is how the tests prove losslessness on every level.

The search is greedy: it repeatedly takes the shape that saves the most coordinates (cells newly
covered minus the coordinates it costs to write: two corners, and one and a half per exception),
over every rectangle whose corners lie on rows and columns of the set, scored at once with
summed-area tables. At most a fifth of a shape may be exceptions, so shapes read as what they are.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from escagent.types import Pos

from .terms import fmt_pos, join_words

ShapeKind = Literal["border", "fill", "line"]
_KIND_RANK: dict[str, int] = {"border": 0, "fill": 1, "line": 2}
#: A shape is only used while exceptions x MAX_EXCEPTION_RATIO <= cells it has in the set.
MAX_EXCEPTION_RATIO = 4
#: Writing cost in half coordinates: a shape's two corners cost 2 x 2, each exception 3 (an
#: exception is harder to read than a corner, so a shape full of holes loses to plain cells).
CORNER_COST = 2
EXCEPTION_COST = 3


@dataclass(frozen=True)
class Shape:
    """A rectangle's border, a filled rectangle, or a straight line, minus ``exceptions``."""

    kind: ShapeKind
    corner1: Pos  # top-left (smallest x and y)
    corner2: Pos  # bottom-right
    exceptions: tuple[Pos, ...] = ()

    def geometry(self) -> set[Pos]:
        """All cells of the shape before exceptions are removed."""
        return _geometry(self.kind, self.corner1, self.corner2)

    def cells(self) -> set[Pos]:
        return self.geometry() - set(self.exceptions)


@dataclass(frozen=True)
class Compression:
    """Shapes (in the order they were chosen, biggest saving first) and the remaining single cells
    (row by row). Shapes may share cells; each shape only claims cells of the set."""

    shapes: tuple[Shape, ...]
    singles: tuple[Pos, ...]

    def cells(self) -> set[Pos]:
        out = set(self.singles)
        for shape in self.shapes:
            out |= shape.cells()
        return out


def _geometry(kind: str, c1: Pos, c2: Pos) -> set[Pos]:
    (x0, y0), (x1, y1) = c1, c2
    cells = {(x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)}
    if kind == "border":
        cells = {(x, y) for (x, y) in cells if x in (x0, x1) or y in (y0, y1)}
    return cells


def reading_order(cells: Iterable[Pos]) -> list[Pos]:
    """Cells sorted row by row, left to right (the order singles are listed in)."""
    return sorted(cells, key=lambda p: (p[1], p[0]))


# --------------------------------------------------------------------------- search
def _pairs(values: list[int]) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.triu_indices(len(values))
    arr = np.asarray(values)
    return arr[lo], arr[hi]


def _rect_sum(
    table: np.ndarray, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray
) -> np.ndarray:
    """Sums over inclusive rectangles from a summed-area table padded by one row and column."""
    return table[y1 + 1, x1 + 1] - table[y0, x1 + 1] - table[y1 + 1, x0] + table[y0, x0]


def _table(mask: np.ndarray) -> np.ndarray:
    out = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
    out[1:, 1:] = mask.cumsum(0).cumsum(1)
    return out


class _Candidates:
    """Every rectangle with corners on the set's rows and columns, as arrays, with what does not
    change during the search (validity, cells in the set, exceptions) computed once."""

    def __init__(self, full: np.ndarray, xs: list[int], ys: list[int]) -> None:
        fx0, fx1 = _pairs(xs)
        fy0, fy1 = _pairs(ys)
        x0, x1, y0, y1 = np.broadcast_arrays(fx0[None, :], fx1[None, :], fy0[:, None], fy1[:, None])
        self.x0, self.x1, self.y0, self.y1 = x0, x1, y0, y1
        w, h = x1 - x0 + 1, y1 - y0 + 1
        area = w * h
        self.ok3 = (w >= 3) & (h >= 3)
        # interior of the rectangle (clamped to a valid index when it does not exist)
        self.ix0, self.iy0 = np.where(self.ok3, x0 + 1, 0), np.where(self.ok3, y0 + 1, 0)
        self.ix1, self.iy1 = np.where(self.ok3, x1 - 1, 0), np.where(self.ok3, y1 - 1, 0)
        tf = _table(full)
        in_set = _rect_sum(tf, x0, y0, x1, y1)
        in_border = in_set - np.where(self.ok3, self._interior(tf), 0)
        perimeter = area - (w - 2) * (h - 2)
        fixed: dict[ShapeKind, tuple[np.ndarray, np.ndarray, np.ndarray]] = {
            "fill": ((w >= 2) & (h >= 2), in_set, area - in_set),
            "line": ((w == 1) ^ (h == 1), in_set, area - in_set),
            "border": (self.ok3, in_border, perimeter - in_border),
        }
        self.kinds: dict[ShapeKind, tuple[np.ndarray, np.ndarray]] = {}
        for kind, (valid, cover, exc) in fixed.items():
            valid = valid & (exc * MAX_EXCEPTION_RATIO <= cover)
            if valid.any():
                self.kinds[kind] = (valid, 2 * CORNER_COST + EXCEPTION_COST * exc)

    def _interior(self, table: np.ndarray) -> np.ndarray:
        return _rect_sum(table, self.ix0, self.iy0, self.ix1, self.iy1)

    def best(self, left: np.ndarray) -> tuple[ShapeKind, Pos, Pos] | None:
        """The shape saving most (then covering most, then border > fill > line, then first in
        (y0, y1, x0, x1) order) for the cells still ``left``, or None if none saves anything."""
        tl = _table(left)
        gain_rect = _rect_sum(tl, self.x0, self.y0, self.x1, self.y1)
        gains = {"fill": gain_rect, "line": gain_rect}
        if "border" in self.kinds:
            gains["border"] = gain_rect - np.where(self.ok3, self._interior(tl), 0)
        best: tuple[tuple[int, int, int], ShapeKind, Pos, Pos] | None = None
        for kind, (valid, cost) in self.kinds.items():
            gain = gains[kind]
            saving = 2 * gain - cost  # in half coordinates
            ok = valid & (saving > 0)
            if not ok.any():
                continue
            score = np.where(ok, saving * 100_000 + gain, -1)
            iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
            key = (int(saving[iy, ix]), int(gain[iy, ix]), -_KIND_RANK[kind])
            if best is None or key > best[0]:
                c1 = (int(self.x0[iy, ix]), int(self.y0[iy, ix]))
                c2 = (int(self.x1[iy, ix]), int(self.y1[iy, ix]))
                best = (key, kind, c1, c2)
        return None if best is None else (best[1], best[2], best[3])


def compress(cells: Iterable[Pos]) -> Compression:
    """Describe ``cells`` as shapes plus single cells, exactly (see the module docstring)."""
    target = set(cells)
    if len(target) < 3:
        return Compression((), tuple(reading_order(target)))
    bx0 = min(x for x, _ in target)
    by0 = min(y for _, y in target)
    width = max(x for x, _ in target) - bx0 + 1
    height = max(y for _, y in target) - by0 + 1
    full = np.zeros((height, width), dtype=np.int64)
    for x, y in target:
        full[y - by0, x - bx0] = 1
    left = full.copy()
    candidates = _Candidates(
        full, sorted({x - bx0 for x, _ in target}), sorted({y - by0 for _, y in target})
    )
    shapes: list[Shape] = []
    while left.sum() >= 3:
        best = candidates.best(left)
        if best is None:
            break
        kind, (x0, y0), (x1, y1) = best
        c1, c2 = (x0 + bx0, y0 + by0), (x1 + bx0, y1 + by0)
        geometry = _geometry(kind, c1, c2)
        shapes.append(Shape(kind, c1, c2, tuple(reading_order(geometry - target))))
        for x, y in geometry & target:
            left[y - by0, x - bx0] = 0
    rest = {(int(x) + bx0, int(y) + by0) for y, x in zip(*np.nonzero(left), strict=True)}
    return Compression(tuple(shapes), tuple(reading_order(rest)))


# --------------------------------------------------------------------------- text
_SHAPE_WORDS: dict[str, str] = {
    "border": "the border of the rectangle from {a} to {b}",
    "fill": "the whole rectangle from {a} to {b}",
    "line": "the line from {a} to {b}",
}


def _line_runs(cells: Iterable[Pos]) -> list[tuple[Pos, Pos]]:
    """Cells grouped into straight runs of three or more (rows first), else single cells, each
    as (first, last); sorted in reading order of the first cell."""
    left = set(cells)
    runs: list[tuple[Pos, Pos]] = []
    for axis in (0, 1):  # 0: along a row, 1: along a column
        for start in reading_order(left):
            if start not in left:
                continue
            prev = (start[0] - 1, start[1]) if axis == 0 else (start[0], start[1] - 1)
            if prev in left:
                continue
            run = [start]
            while True:
                x, y = run[-1]
                nxt = (x + 1, y) if axis == 0 else (x, y + 1)
                if nxt not in left:
                    break
                run.append(nxt)
            if len(run) >= 3:
                runs.append((run[0], run[-1]))
                left -= set(run)
    runs.extend((p, p) for p in left)
    return sorted(runs, key=lambda r: (r[0][1], r[0][0]))


def cell_list(cells: Iterable[Pos]) -> str:
    """ "(1,2)", "(1,2) and (3,4)", "(1,2), (3,4) to (3,9) and (5,5)": runs of three or more
    cells in a row or column are written "first to last"."""
    items = [
        fmt_pos(a) if a == b else f"{fmt_pos(a)} to {fmt_pos(b)}" for a, b in _line_runs(cells)
    ]
    return join_words(items)


def render(compression: Compression) -> str:
    """The compression as text: shapes separated by "; ", then "plus" the single cells."""
    parts = []
    for shape in compression.shapes:
        text = _SHAPE_WORDS[shape.kind].format(a=fmt_pos(shape.corner1), b=fmt_pos(shape.corner2))
        if shape.exceptions:
            text += ", except " + cell_list(shape.exceptions)
        parts.append(text)
    if compression.singles:
        singles = join_words([fmt_pos(p) for p in compression.singles])
        parts.append(("plus " if parts else "") + singles)
    return "; ".join(parts)


def describe_cells(cells: Iterable[Pos]) -> str:
    """:func:`render` of :func:`compress`: the compact, exact text of a set of cells."""
    return render(compress(cells))


_POS = r"\((-?\d+),(-?\d+)\)"
_SHAPE_RE = re.compile(
    r"^(?:the (?P<kind>border of the rectangle|whole rectangle|line) from "
    + _POS.replace("(-?", "(?P<a>-?", 1).replace("(-?", "(?P<b>-?", 1)
    + " to "
    + _POS.replace("(-?", "(?P<c>-?", 1).replace("(-?", "(?P<d>-?", 1)
    + r")(?:, except (?P<exc>.+))?$"
)
_KIND_OF_WORDS = {"border of the rectangle": "border", "whole rectangle": "fill", "line": "line"}
_ITEM_RE = re.compile(rf"^{_POS}(?: to {_POS})?$")


def _parse_items(text: str) -> set[Pos]:
    out: set[Pos] = set()
    for item in re.split(r", | and ", text.strip()):
        m = _ITEM_RE.match(item.strip())
        if m is None:
            raise ValueError(f"cannot read cell item {item!r}")
        a = (int(m.group(1)), int(m.group(2)))
        b = (int(m.group(3)), int(m.group(4))) if m.group(3) is not None else a
        if a[0] != b[0] and a[1] != b[1]:
            raise ValueError(f"{item!r} is not a straight run")
        c1 = (min(a[0], b[0]), min(a[1], b[1]))
        c2 = (max(a[0], b[0]), max(a[1], b[1]))
        out |= _geometry("line", c1, c2)
    return out


def parse_cells(text: str) -> set[Pos]:
    """The cell set a :func:`render` text stands for (its exact inverse); ValueError if the text
    is not in that format."""
    out: set[Pos] = set()
    text = text.strip().rstrip(".")
    if not text:
        return out
    for part in text.split("; "):
        part = part.removeprefix("plus ")
        m = _SHAPE_RE.match(part)
        if m is None:
            out |= _parse_items(part)
            continue
        kind = _KIND_OF_WORDS[m.group("kind")]
        c1 = (int(m.group("a")), int(m.group("b")))
        c2 = (int(m.group("c")), int(m.group("d")))
        exc = _parse_items(m.group("exc")) if m.group("exc") else set()
        if kind == "line" and c1[0] != c2[0] and c1[1] != c2[1]:
            raise ValueError(f"{part!r} is not a straight line")
        geometry = _geometry(kind, c1, c2)
        if not exc <= geometry:
            raise ValueError(f"exceptions outside the shape in {part!r}")
        out |= geometry - exc
    return out
