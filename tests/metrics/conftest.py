"""Fixtures of the metrics tests: small hand-made levels and the replay of the thesis' runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.levels import Level, parse_level

from escagent.metrics.recorded import ScoredRun, load_runs, score_runs


def tiny_level(row: str, start: tuple[int, int] = (1, 1), discoveries: str = "") -> Level:
    """A 3-row level: walls above and below ``row``; the agent starts at ``start`` facing right.
    A goal is appended at the end of the row when ``row`` has none."""
    if "g" not in row:
        row += "g"
    width = len(row)
    text = (
        f"name: tiny\nstart: {start[0]}, {start[1]}\ndirection: right\n"
        f"discoveries: {discoveries}\ngrid:\n{'w' * width}\n{row}\n{'w' * width}\n"
    )
    return parse_level(text)


@pytest.fixture(scope="session")
def thesis_scored(reference: Path) -> dict[str, list[ScoredRun]]:
    """Both recorded-run files of the thesis replayed and scored (about a second)."""
    return {
        name: score_runs(load_runs(reference / f"{name}.json"))
        for name in ("thesis_runs", "thesis_lvl5_runs")
    }


@pytest.fixture(scope="session")
def tiny():
    """The :func:`tiny_level` factory."""
    return tiny_level
