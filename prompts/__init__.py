"""Prompt templates and prompt data, shipped as files beside this module.

``load_template("thesis/no_nlwm_base")`` reads ``prompts/thesis/no_nlwm_base.txt`` (see
:mod:`escagent.prompts.template` for the format); ``render("thesis/system")`` loads and renders in
one go; ``load_data("thesis/nlwm_gold.json")`` reads a JSON data file. A path to a template file of
your own works wherever a built-in name does.
"""

from __future__ import annotations

import copy
import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from .template import (
    PLACEHOLDER,
    VARIABLE_TYPES,
    PromptTemplate,
    TemplateError,
    Variable,
    parse_template,
    read_template_file,
)

PROMPTS_DIR = Path(__file__).resolve().parent
TEMPLATE_SUFFIX = ".txt"


def template_path(name: str | Path) -> Path:
    """The file of a built-in template name (``thesis/system``) or the given file path."""
    candidate = Path(name)
    if candidate.suffix == TEMPLATE_SUFFIX and candidate.is_file():
        return candidate
    builtin = PROMPTS_DIR / f"{name}{TEMPLATE_SUFFIX}"
    if builtin.is_file():
        return builtin
    known = ", ".join(list_templates()) or "none"
    raise TemplateError(f"no prompt template {str(name)!r}; built-in templates: {known}")


@lru_cache(maxsize=128)
def _load_cached(path: Path, name: str, mtime_ns: int) -> PromptTemplate:
    return read_template_file(path, name)


def load_template(name: str | Path) -> PromptTemplate:
    """Load (and cache) a built-in template by name, or a template file by path."""
    path = template_path(name)
    try:
        display = path.relative_to(PROMPTS_DIR).with_suffix("").as_posix()
    except ValueError:
        display = str(path)
    return _load_cached(path, display, path.stat().st_mtime_ns)


def render(name: str | Path, **values: Any) -> str:
    """Load a template and render it strictly with ``values``."""
    return load_template(name).render(**values)


def list_templates() -> list[str]:
    """Names of every built-in template, sorted."""
    return sorted(
        p.relative_to(PROMPTS_DIR).with_suffix("").as_posix()
        for p in PROMPTS_DIR.rglob(f"*{TEMPLATE_SUFFIX}")
    )


@lru_cache(maxsize=32)
def _data_cached(name: str) -> Any:
    path = PROMPTS_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"no prompt data file {name!r} in {PROMPTS_DIR}")
    return json.loads(path.read_text(encoding="utf-8"))


def load_data(name: str) -> Any:
    """A JSON data file shipped with the prompts (e.g. ``thesis/nlwm_gold.json``); a fresh copy,
    so callers may change it."""
    return copy.deepcopy(_data_cached(name))


__all__ = [
    "PLACEHOLDER",
    "PROMPTS_DIR",
    "VARIABLE_TYPES",
    "PromptTemplate",
    "TemplateError",
    "Variable",
    "list_templates",
    "load_data",
    "load_template",
    "parse_template",
    "read_template_file",
    "render",
    "template_path",
]
