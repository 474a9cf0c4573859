"""Fixtures for the experiment tests: config files written from dicts, cheap scripted grids."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

#: A scripted single-shot reply that walks lvl_1's (and lvl_5's) straight path: 14 x RIGHT.
RIGHT_14 = {"plan": "go right", "actionSeq": [0] * 14}


def scripted_model(reply: Any = None, label: str = "script", **options: Any) -> dict[str, Any]:
    """A models-axis entry with the scripted backend repeating one reply."""
    return {
        "label": label,
        "backend": "scripted",
        "options": {
            "replies": [RIGHT_14 if reply is None else reply],
            "when_exhausted": "repeat",
            **options,
        },
    }


@pytest.fixture
def write_config(tmp_path: Path) -> Callable[..., Path]:
    """``write_config(data, name="exp.yaml")`` writes YAML (or TOML text for ``.toml``)."""

    def write(data: Any, name: str = "exp.yaml") -> Path:
        path = tmp_path / name
        text = data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False)
        path.write_text(text, encoding="utf-8")
        return path

    return write


def small_grid(**overrides: Any) -> dict[str, Any]:
    """random (once per level and seed) + scripted single-shot (x 2 prompts)."""
    data: dict[str, Any] = {
        "name": "small",
        "levels": ["lvl_1", "lvl_5"],
        "seeds": {"start": 0, "count": 2},
        "agents": [
            {"name": "random", "options": {"max_steps": 60}},
            {"name": "single-shot"},
        ],
        "axes": {"models": [scripted_model()], "prompts": ["base", "cot"]},
    }
    data.update(overrides)
    return data
