"""Prompt templates as files, with declared and typed variables, rendered strictly.

A template file is a YAML header between two ``---`` lines, then the body, verbatim to the end of
the file (no newline is added or removed, trailing spaces count)::

    ---
    description: What the prompt is for.
    source: Where its words come from.
    variables:
      obs: {type: str, description: the encoded observation}
    ---
    [Observation] {{obs}} ...

Placeholders are ``{{name}}`` (spaces inside the braces allowed). Loading checks that every
placeholder is declared and every declared variable is used; rendering checks that the caller gives
exactly the declared variables, each of its declared type. Every violation is a
:class:`TemplateError` naming the template and what to fix, so a prompt can never go out to a model
with a hole or a silently ignored value in it. Rendering is a pure function of the values.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: ``{{ name }}``; anything else between double braces is a malformed placeholder.
PLACEHOLDER = re.compile(r"\{\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}\}")
_ANY_DOUBLE_BRACE = re.compile(r"\{\{.*?\}\}", re.DOTALL)
_DELIMITER = "---\n"


class TemplateError(ValueError):
    """A template file is malformed, or a render call does not fit the template's variables."""


def _is_str(value: object) -> bool:
    return isinstance(value, str)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_float(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


#: Declarable variable types: name -> check of a value. Values are inserted with ``str()``.
VARIABLE_TYPES: dict[str, Any] = {"str": _is_str, "int": _is_int, "float": _is_float}


@dataclass(frozen=True)
class Variable:
    """One declared template variable."""

    name: str
    type: str
    description: str = ""


@dataclass(frozen=True)
class PromptTemplate:
    """A parsed template: its metadata, declared variables and verbatim body."""

    name: str
    body: str
    variables: dict[str, Variable] = field(default_factory=dict)
    description: str = ""
    source: str = ""

    def render(self, **values: Any) -> str:
        """Fill every placeholder; raise :class:`TemplateError` on a missing, unknown or mistyped
        variable."""
        missing = sorted(set(self.variables) - set(values))
        unknown = sorted(set(values) - set(self.variables))
        problems = []
        if missing:
            problems.append(f"missing variable(s) {', '.join(missing)}")
        if unknown:
            problems.append(f"unknown variable(s) {', '.join(unknown)}")
        for name in sorted(set(values) & set(self.variables)):
            var = self.variables[name]
            if not VARIABLE_TYPES[var.type](values[name]):
                got = type(values[name]).__name__
                problems.append(f"variable {name} must be {var.type}, got {got}")
        if problems:
            declared = ", ".join(f"{v.name}: {v.type}" for v in self.variables.values()) or "none"
            raise TemplateError(
                f"cannot render prompt template {self.name!r}: {'; '.join(problems)} "
                f"(it declares: {declared})"
            )
        return PLACEHOLDER.sub(lambda m: str(values[m.group(1)]), self.body)


def parse_template(text: str, name: str = "<string>") -> PromptTemplate:
    """Parse template text (header + body); raise :class:`TemplateError` with what to fix."""
    if not text.startswith(_DELIMITER):
        raise TemplateError(
            f"prompt template {name!r} must start with a '---' line, then its YAML header "
            "(description, source, variables) and another '---' line"
        )
    end = text.find("\n" + _DELIMITER, len(_DELIMITER) - 1)
    if end < 0:
        raise TemplateError(f"prompt template {name!r}: the header has no closing '---' line")
    header_text = text[len(_DELIMITER) : end + 1]
    body = text[end + 1 + len(_DELIMITER) :]
    try:
        header = yaml.safe_load(header_text) or {}
    except yaml.YAMLError as err:
        raise TemplateError(f"prompt template {name!r}: header is not valid YAML: {err}") from None
    if not isinstance(header, dict):
        raise TemplateError(f"prompt template {name!r}: the header must be a YAML mapping")
    known = {"description", "source", "variables"}
    extra = sorted(set(header) - known)
    if extra:
        raise TemplateError(
            f"prompt template {name!r}: unknown header key(s) {', '.join(extra)} "
            f"(known: {', '.join(sorted(known))})"
        )
    variables = _parse_variables(header.get("variables") or {}, name)
    _check_placeholders(body, variables, name)
    return PromptTemplate(
        name=name,
        body=body,
        variables=variables,
        description=str(header.get("description", "")),
        source=str(header.get("source", "")),
    )


def _parse_variables(raw: Any, name: str) -> dict[str, Variable]:
    if not isinstance(raw, dict):
        raise TemplateError(
            f"prompt template {name!r}: 'variables' must map names to {{type, description}}"
        )
    out: dict[str, Variable] = {}
    for var_name, spec in raw.items():
        if not isinstance(var_name, str) or not PLACEHOLDER.fullmatch("{{" + var_name + "}}"):
            raise TemplateError(f"prompt template {name!r}: {var_name!r} is not a variable name")
        spec = {"type": spec} if isinstance(spec, str) else spec
        if not isinstance(spec, dict) or spec.get("type") not in VARIABLE_TYPES:
            raise TemplateError(
                f"prompt template {name!r}: variable {var_name} needs a type, one of "
                f"{', '.join(VARIABLE_TYPES)}"
            )
        out[var_name] = Variable(var_name, spec["type"], str(spec.get("description", "")))
    return out


def _check_placeholders(body: str, variables: dict[str, Variable], name: str) -> None:
    for match in _ANY_DOUBLE_BRACE.finditer(body):
        if not PLACEHOLDER.fullmatch(match.group(0)):
            raise TemplateError(
                f"prompt template {name!r}: malformed placeholder {match.group(0)[:40]!r}; "
                "write {{name}} with a declared variable name"
            )
    used = {m.group(1) for m in PLACEHOLDER.finditer(body)}
    undeclared = sorted(used - set(variables))
    unused = sorted(set(variables) - used)
    if undeclared:
        raise TemplateError(
            f"prompt template {name!r}: placeholder(s) {', '.join(undeclared)} are not declared "
            "under 'variables' in the header"
        )
    if unused:
        raise TemplateError(
            f"prompt template {name!r}: declared variable(s) {', '.join(unused)} never appear in "
            "the body; remove them from the header or use them"
        )


def read_template_file(path: str | Path, name: str | None = None) -> PromptTemplate:
    """Read a template file exactly (bytes decoded as UTF-8, no newline translation)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise TemplateError(f"cannot read prompt template {path}: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise TemplateError(f"prompt template {path} is not UTF-8: {err}") from None
    return parse_template(text, name or str(path))
