"""Strict rendering: declared, typed variables; every mismatch is an error that says what to fix."""

from __future__ import annotations

from pathlib import Path

import pytest
from escagent.prompts import (
    TemplateError,
    list_templates,
    load_template,
    parse_template,
    read_template_file,
    render,
)

GOOD = """---
description: a test prompt
variables:
  who: {type: str, description: the addressee}
  n: int
  t: {type: float}
---
Hello {{who}}, take {{ n }} steps in {{t}} s. {{who}} again; literal { braces } stay.
"""


def test_renders_every_placeholder_deterministically() -> None:
    tpl = parse_template(GOOD, "good")
    assert tpl.description == "a test prompt"
    assert list(tpl.variables) == ["who", "n", "t"]
    assert tpl.variables["who"].description == "the addressee"
    out = tpl.render(who="Ada", n=3, t=1.5)
    assert out == "Hello Ada, take 3 steps in 1.5 s. Ada again; literal { braces } stay.\n"
    assert tpl.render(t=1.5, n=3, who="Ada") == out


def test_values_are_not_re_expanded() -> None:
    tpl = parse_template(GOOD, "good")
    assert "{{n}}" in tpl.render(who="{{n}}", n=1, t=0.0)


def test_missing_variable_is_an_error() -> None:
    with pytest.raises(TemplateError, match=r"'good'.*missing variable\(s\) n, t"):
        parse_template(GOOD, "good").render(who="Ada")


def test_unknown_variable_is_an_error() -> None:
    with pytest.raises(TemplateError, match=r"unknown variable\(s\) colour"):
        parse_template(GOOD, "good").render(who="Ada", n=1, t=2.0, colour="red")


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"who": 5, "n": 1, "t": 1.0}, "who must be str, got int"),
        ({"who": "a", "n": "1", "t": 1.0}, "n must be int, got str"),
        ({"who": "a", "n": True, "t": 1.0}, "n must be int, got bool"),
        ({"who": "a", "n": 1, "t": None}, "t must be float, got NoneType"),
    ],
)
def test_wrong_type_is_an_error(values: dict[str, object], message: str) -> None:
    with pytest.raises(TemplateError, match=message):
        parse_template(GOOD, "good").render(**values)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("Hello {{who}}", "must start with a '---' line"),
        ("---\nvariables: {}\nHello", "no closing '---' line"),
        ("---\nvariables: [\n---\nx", "header is not valid YAML"),
        ("---\n- a\n---\nx", "must be a YAML mapping"),
        ("---\ntitle: x\n---\nx", r"unknown header key\(s\) title"),
        ("---\nvariables: {who: {type: list}}\n---\n{{who}}", "needs a type"),
        ("---\nvariables: {2x: str}\n---\nx", "is not a variable name"),
        ("---\n---\nHello {{who}}", r"placeholder\(s\) who are not declared"),
        ("---\nvariables: {who: str}\n---\nHello", r"declared variable\(s\) who never appear"),
        ("---\nvariables: {who: str}\n---\n{{who}} {{ who.name }}", "malformed placeholder"),
    ],
)
def test_malformed_templates_are_rejected_at_load(text: str, message: str) -> None:
    with pytest.raises(TemplateError, match=message):
        parse_template(text, "bad")


def test_body_is_verbatim_to_the_last_byte() -> None:
    tpl = parse_template("---\n---\n line one \n\n trailing spaces  ", "raw")
    assert tpl.render() == " line one \n\n trailing spaces  "


def test_files_are_read_without_newline_translation(tmp_path: Path) -> None:
    path = tmp_path / "crlf.txt"
    path.write_bytes(b"---\nvariables: {x: str}\n---\na\r\n{{x}}\r\n")
    assert read_template_file(path).render(x="b") == "a\r\nb\r\n"
    assert render(path, x="c") == "a\r\nc\r\n"


def test_unreadable_or_unknown_templates() -> None:
    with pytest.raises(TemplateError, match="no prompt template 'thesis/nope'; built-in"):
        load_template("thesis/nope")
    with pytest.raises(TemplateError, match="cannot read prompt template"):
        read_template_file("/nonexistent/prompt.txt")


def test_builtin_templates_all_load() -> None:
    names = list_templates()
    for want in ("thesis/system", "thesis/no_nlwm_base", "thesis/nlwm_cot"):
        assert want in names
    for name in names:
        tpl = load_template(name)
        assert tpl.source, f"{name} must say where its words come from"
    assert load_template("thesis/system").variables == {}
    assert set(load_template("thesis/nlwm_base").variables) == {"obs", "nlwm"}
