"""``package.module:name`` import paths, resolved in one place.

Registries name what they build by import path, not by import (Gymnasium's ``entry_point``
strings): agents, backends, sweep engines, LangChain chat models, and the level generator that a
lower layer reaches by name (``escagent.levels.generated.DRAW_LOADER``). The module is imported
on first use, so naming a heavy backend costs nothing until it is built. :func:`import_object`
is the one reader of that form, with one error message for every caller.
"""

from __future__ import annotations

import importlib
from typing import Any

#: The form an import path takes, as the error message spells it.
FORM = "'package.module:name' (e.g. 'escagent.agents.oracle:OracleAgent')"


class ImportPathError(ValueError):
    """An import path that is malformed or names nothing importable.

    ``missing_module`` is the module that could not be imported (None when the path is malformed
    or the module lacks the attribute), so a caller can name the package to install.
    """

    def __init__(self, message: str, missing_module: str | None = None) -> None:
        super().__init__(message)
        self.missing_module = missing_module


def split_path(target: str) -> tuple[str, str]:
    """``(module, attribute)`` of ``module:attr``; the attribute may be dotted (``mod:Cls.meth``)
    or empty (``mod:`` or ``mod`` names the module itself)."""
    module_name, _, attr = target.partition(":")
    if not module_name or any(not part for part in module_name.split(".")):
        raise ImportPathError(f"{target!r} is not an import path: expected {FORM}")
    if attr and any(not part.isidentifier() for part in attr.split(".")):
        raise ImportPathError(f"{target!r} is not an import path: expected {FORM}")
    return module_name, attr


def import_object(target: str, *, require_attr: bool = True) -> Any:
    """The object ``target`` (``package.module:name``) names, importing its module.

    ``require_attr=False`` also accepts a bare module (``package.module``). Raises
    :class:`ImportPathError` (a ``ValueError``) saying which part failed: the form, the import of
    the module (with the import's own message), or the attribute.
    """
    module_name, attr = split_path(target)
    if require_attr and not attr:
        raise ImportPathError(f"{target!r} is not an import path (no ':name'): expected {FORM}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ImportPathError(
            f"cannot import {target!r}: module {module_name!r} does not import ({err})",
            missing_module=err.name if _is_missing(err, module_name) else None,
        ) from err
    obj: Any = module
    for depth, part in enumerate(attr.split(".") if attr else ()):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            owner = ".".join([module_name, *attr.split(".")[:depth]])
            raise ImportPathError(
                f"cannot import {target!r}: {owner!r} has no attribute {part!r}"
            ) from None
    return obj


def _is_missing(err: ImportError, module_name: str) -> bool:
    """Whether the import failed because (a parent of) ``module_name`` is not installed, rather
    than inside the module's own code."""
    missing = getattr(err, "name", None)
    return (
        isinstance(err, ModuleNotFoundError)
        and bool(missing)
        and (module_name == missing or module_name.startswith(f"{missing}."))
    )
