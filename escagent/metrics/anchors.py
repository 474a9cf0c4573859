"""The thesis' published numbers, bundled with the package as ``escagent/data/thesis_results.json``.

Reports draw them beside our results (human completion, PPO per level and on the lvl_5 variants,
LLM single-shot counts by condition, LLM lvl_5 variants) and ``replay-thesis`` checks our replay
against them. The file's ``_source`` names the thesis; keys starting with ``_`` are notes.
"""

from __future__ import annotations

import copy
import json
from functools import cache
from importlib import resources
from typing import Any

ANCHOR_FILE = "thesis_results.json"


@cache
def _parsed() -> dict[str, Any]:
    text = resources.files("escagent").joinpath("data", ANCHOR_FILE).read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data


def load_anchors() -> dict[str, Any]:
    """The whole anchor file (a fresh copy: callers may modify it)."""
    return copy.deepcopy(_parsed())


def strip_notes(data: Any) -> Any:
    """``data`` without the ``_``-prefixed note keys, recursively (for comparisons)."""
    if isinstance(data, dict):
        return {k: strip_notes(v) for k, v in data.items() if not str(k).startswith("_")}
    return data


def anchor_source() -> str:
    """Where the anchor numbers come from (the thesis, its repository and sections)."""
    return str(_parsed()["_source"])


def anchor(section: str, *path: str) -> Any:
    """One part of the anchors without notes, e.g. ``anchor("llm_single_shot", "byModel")`` or
    ``anchor("ppo_by_level", "lvl_5", "Completeness")``; ``KeyError`` names what is missing."""
    node: Any = _parsed()
    for key in (section, *path):
        if not isinstance(node, dict) or key not in node:
            known = [k for k in node if not k.startswith("_")] if isinstance(node, dict) else []
            raise KeyError(f"no anchor {key!r} under {section!r}{list(path)}; known: {known}")
        node = node[key]
    return strip_notes(copy.deepcopy(node))
