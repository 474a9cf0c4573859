"""Names of generator draws: ``generated:<mechanics>@<WxH>[,option=value...]/<seed>``.

``generated:crate_button+key_keydoor@12x12`` names a distribution (what ``EscGrid-Gen-v0`` and
``escagent rl train --levels`` draw from); one level of it is the first verified level the
generator makes from a seed, ``generated:crate_button+key_keydoor@12x12/123``. Options that differ
from the generator's defaults follow the size: ``split=test``, ``min_steps=N``, ``max_steps=N``,
``budget=N``, ``distractors=no``. Every ``EscGrid-Gen-v0`` level carries such a name, so
``--level NAME`` (or ``escagent levels show NAME --source > FILE.level``) loads the level an
environment drew, byte for byte. Loading a name runs the generator (a few oracle searches).
"""

from __future__ import annotations

from typing import Any

from .loader import GENERATED_PREFIX, Level, LevelError

_DEFAULTS: dict[str, Any] = {
    "split": "train",
    "min_steps": 1,
    "max_steps": None,
    "budget": 20_000,
    "distractors": True,
}
_OPTIONS = tuple(_DEFAULTS)


def distribution_name(spec: Any) -> str:
    """``<mechanics>@<WxH>[,option=value...]`` of a :class:`~.generate.Spec` (defaults left out)."""
    head = "+".join(m.value for m in spec.mechanics) + f"@{spec.width}x{spec.height}"
    for option in _OPTIONS:
        value = getattr(spec, option)
        if value != _DEFAULTS[option]:
            shown = ("yes" if value else "no") if isinstance(value, bool) else value
            head += f",{option}={shown}"
    return head


def reference(spec: Any, seed: int) -> str:
    """The name of the level :func:`~.generate.generate` makes first from ``spec`` and ``seed``."""
    return f"{GENERATED_PREFIX}{distribution_name(spec)}/{seed}"


def parse_distribution(text: str, ref: str = "") -> Any:
    """The :class:`~.generate.Spec` of ``<mechanics>@<WxH>[,option=value...]`` (mechanics joined
    by ``+``); a :class:`LevelError` saying what is wrong otherwise."""
    from .generate import GenerateError, Spec, parse_mechanics, parse_size

    ref = ref or f"{GENERATED_PREFIX}{text}"
    mechanics, _, rest = text.partition("@")
    size, *options = rest.split(",")
    fields: dict[str, Any] = {}
    try:
        for option in options:
            key, sep, value = option.partition("=")
            if not sep or key not in _OPTIONS:
                raise GenerateError(
                    f"option {option!r}: expected one of {', '.join(o + '=...' for o in _OPTIONS)}"
                )
            fields[key] = _option_value(key, value)
        width, height = parse_size(size)
        return Spec(parse_mechanics(mechanics.replace("+", ",")), width, height, **fields)
    except (GenerateError, TypeError) as err:
        raise LevelError(
            ref,
            [
                f"{ref!r}: {err}; a generator draw is named "
                f"'{GENERATED_PREFIX}<mechanics>@<WxH>[,split=test,...]/<seed>', e.g. "
                f"{GENERATED_PREFIX}crate_button+key_keydoor@12x12/7"
            ],
        ) from None


def _option_value(key: str, value: str) -> Any:
    from .generate import GenerateError

    if key == "split":
        return value
    if key == "distractors":
        if value not in ("yes", "no"):
            raise GenerateError(f"distractors={value!r}: expected yes or no")
        return value == "yes"
    if not value.isdigit():
        raise GenerateError(f"{key}={value!r}: expected a whole number")
    return int(value)


def draw_named(spec: Any, seed: int) -> tuple[Level | None, Any]:
    """The first verified level of ``spec`` from ``seed``, named by :func:`reference` (None if
    the generator's draws ran out), and the generator's report."""
    from .generate import generate

    report = generate(spec, 1, seed)
    if not report.levels:
        return None, report
    name = reference(spec, seed)
    return report.levels[0].model_copy(update={"name": name, "source": name}), report


def load_drawn(ref: str) -> Level:
    """The level ``generated:<distribution>/<seed>`` names, made by the generator."""
    body = ref.removeprefix(GENERATED_PREFIX)
    text, sep, seed = body.rpartition("/")
    if not sep or not seed.isdigit():
        raise LevelError(
            ref,
            [
                f"{ref!r} names a distribution, not one level; one level of it is "
                f"'{GENERATED_PREFIX}{body}/<seed>' (a whole number)"
            ],
        )
    spec = parse_distribution(text, ref)
    level, report = draw_named(spec, int(seed))
    if level is None:
        raise LevelError(
            ref,
            [
                f"{ref!r}: the generator made no verified level from seed {seed} in "
                f"{report.draws} draws ({dict(report.rejected)}); try another seed"
            ],
        )
    return level


__all__ = [
    "distribution_name",
    "draw_named",
    "load_drawn",
    "parse_distribution",
    "reference",
]
