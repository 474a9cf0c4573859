"""The cell compression is exact: the text expands back to the very cell set, on every built-in
level and on random sets (structured and noisy), and every shape only states true things."""

from __future__ import annotations

import random

import pytest
from escagent.levels import builtin_names, load_level

from escagent.reporting.shapes import (
    MAX_EXCEPTION_RATIO,
    Shape,
    cell_list,
    compress,
    describe_cells,
    parse_cells,
)


def _check_exact(cells: set[tuple[int, int]]) -> str:
    comp = compress(cells)
    assert comp.cells() == cells
    for shape in comp.shapes:
        assert shape.cells() <= cells  # a shape never claims a cell outside the set
        assert not set(shape.exceptions) & cells  # an exception is never in the set
        assert set(shape.exceptions) <= shape.geometry()
        assert len(shape.exceptions) * MAX_EXCEPTION_RATIO <= len(shape.cells())
    text = describe_cells(cells)
    assert parse_cells(text) == cells, text
    return text


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_letter_set_round_trips(name: str) -> None:
    level = load_level(name)
    for letter in sorted({ch for row in level.grid for ch in row} - {"."}):
        _check_exact(set(level.cells(letter)))


def _random_set(rng: random.Random) -> set[tuple[int, int]]:
    w, h = rng.randint(3, 30), rng.randint(3, 30)
    cells: set[tuple[int, int]] = set()
    for _ in range(rng.randint(0, 4)):  # rectangles, borders and lines with holes
        x0, y0 = rng.randrange(w), rng.randrange(h)
        x1, y1 = rng.randint(x0, w - 1), rng.randint(y0, h - 1)
        border = rng.random() < 0.5
        for x in range(x0, x1 + 1):
            for y in range(y0, y1 + 1):
                if border and x not in (x0, x1) and y not in (y0, y1):
                    continue
                if rng.random() > 0.1:
                    cells.add((x, y))
    for _ in range(rng.randint(0, 25)):  # noise
        cells.add((rng.randrange(w), rng.randrange(h)))
    return cells


def test_random_sets_round_trip() -> None:
    rng = random.Random(1234)
    for _ in range(150):
        _check_exact(_random_set(rng))


def test_dense_random_sets_round_trip() -> None:
    rng = random.Random(99)
    for _ in range(40):
        w, h = rng.randint(3, 22), rng.randint(3, 22)
        p = rng.random()
        _check_exact({(x, y) for x in range(w) for y in range(h) if rng.random() < p})


def test_ring_with_gap_is_one_border() -> None:
    ring = {(x, y) for x in range(3, 19) for y in range(5, 17) if x in (3, 18) or y in (5, 16)}
    ring.discard((18, 8))
    assert describe_cells(ring) == (
        "the border of the rectangle from (3,5) to (18,16), except (18,8)"
    )


def test_filled_rectangle_with_hole_and_lines() -> None:
    box = {(x, y) for x in range(6, 11) for y in range(10, 15)} - {(8, 12)}
    assert describe_cells(box) == "the whole rectangle from (6,10) to (10,14), except (8,12)"
    assert describe_cells({(6, 10), (7, 10), (8, 10), (9, 10), (10, 10)}) == (
        "the line from (6,10) to (10,10)"
    )
    assert describe_cells({(2, 1), (2, 2), (2, 3)}) == "the line from (2,1) to (2,3)"


def test_small_sets_are_listed_in_reading_order() -> None:
    assert describe_cells(set()) == ""
    assert describe_cells({(4, 2)}) == "(4,2)"
    assert describe_cells({(9, 1), (1, 2)}) == "(9,1) and (1,2)"
    assert describe_cells({(9, 1), (1, 2), (5, 0)}) == "(5,0), (9,1) and (1,2)"


def test_hollow_box_with_centre_is_border_plus_cell() -> None:
    box = {(x, y) for x in range(6, 11) for y in range(10, 15) if x in (6, 10) or y in (10, 14)}
    assert describe_cells(box | {(8, 12)}) == (
        "the border of the rectangle from (6,10) to (10,14); plus (8,12)"
    )


def test_exceptions_in_a_row_are_written_as_a_range() -> None:
    ring = {(x, y) for x in range(3, 19) for y in range(5, 17) if x in (3, 18) or y in (5, 16)}
    ring -= {(18, y) for y in range(7, 12)}
    text = describe_cells(ring)
    assert text == "the border of the rectangle from (3,5) to (18,16), except (18,7) to (18,11)"
    assert parse_cells(text) == ring


def test_compression_is_deterministic_whatever_the_input_order() -> None:
    rng = random.Random(7)
    cells = _random_set(rng)
    as_list = sorted(cells)
    texts = {describe_cells(as_list)}
    for _ in range(5):
        rng.shuffle(as_list)
        texts.add(describe_cells(as_list))
    assert len(texts) == 1


def test_cell_list_and_parse_of_bad_text() -> None:
    assert cell_list([(1, 1), (1, 2), (1, 3), (5, 5)]) == "(1,1) to (1,3) and (5,5)"
    with pytest.raises(ValueError):
        parse_cells("the line from (1,1) to (3,3)")
    with pytest.raises(ValueError):
        parse_cells("a cloud of cells")
    with pytest.raises(ValueError):
        parse_cells("the line from (1,1) to (1,4), except (2,2)")


def test_shape_geometry() -> None:
    border = Shape("border", (0, 0), (2, 2))
    assert len(border.geometry()) == 8 and (1, 1) not in border.geometry()
    assert Shape("fill", (0, 0), (2, 1), ((1, 1),)).cells() == {
        (0, 0),
        (1, 0),
        (2, 0),
        (0, 1),
        (2, 1),
    }
