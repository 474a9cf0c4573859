"""Shared test fixtures. Reference material lives in ../shared beside the repository."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
REFERENCE = SHARED / "reference"


@pytest.fixture(scope="session")
def reference() -> Path:
    """Folder of the thesis' reference material (skips when it is absent)."""
    if not REFERENCE.is_dir():
        pytest.skip(f"reference material not found at {REFERENCE}")
    return REFERENCE


def load_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))
