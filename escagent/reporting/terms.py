"""How the reporter names things: cells in colour terms (default) or by object name (ablation).

Colour terms describe only what an agent sees, so it must find out by acting what "orange" does;
``names`` mode reveals the object kinds (crate, button, false wall, ...) and is an ablation switch.
One table row per kind keeps both vocabularies in one place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from escagent import vocab
from escagent.types import Pos

ReportMode = Literal["colours", "names"]
MODES: tuple[ReportMode, ...] = ("colours", "names")


@dataclass(frozen=True)
class Term:
    """The words for one kind: its look (colour mode) and its name (names mode)."""

    look: str  # "orange", "hollow blue": what the agent sees
    name: str  # "orange crate": the object, names mode only


#: Every kind of :mod:`escagent.vocab`. An open button door is drawn as a hollow square, so colour
#: mode calls it "hollow blue" (the agent can see the difference, not the meaning).
TERMS: dict[str, Term] = {
    "wall": Term("grey", "grey wall"),
    "goal": Term("green", "green goal"),
    "crate": Term("orange", "orange crate"),
    "key_crate": Term("purple", "purple key crate"),
    "button": Term("pink", "pink button"),
    "button_door": Term("blue", "closed blue door"),
    "open_button_door": Term("hollow blue", "open blue door"),
    "key": Term("yellow", "yellow key"),
    "key_door": Term("cyan", "cyan key door"),
    "false_wall": Term("brown", "brown false wall"),
}

#: Order in which colour groups are listed (the vocabulary's order: grey, green, orange, ...).
KIND_ORDER: tuple[str, ...] = tuple(spec.kind for spec in vocab.OBJECTS)

#: Kind of a crate by its colour (events give a crate's colour only).
CRATE_KIND_BY_COLOUR: dict[str, str] = {"orange": "crate", "purple": "key_crate"}

DIRECTIONS = vocab.DIRECTION_NAMES

COORDINATE_NOTE = (
    "Coordinates are (x,y): x is the column, counted from 0 at the left; y is the row, counted "
    "from 0 at the top. Moving right adds 1 to x, left subtracts 1 from x, down adds 1 to y, up "
    "subtracts 1 from y."
)


def check_mode(mode: str) -> ReportMode:
    """Return ``mode`` if it is a reporter mode, else raise a ValueError that lists the modes."""
    if mode not in MODES:
        raise ValueError(f"unknown reporter mode {mode!r}; use one of {', '.join(MODES)}")
    return mode


def term(kind: str) -> Term:
    """The table row of ``kind`` (a clear error for a kind the vocabulary lacks)."""
    try:
        return TERMS[kind]
    except KeyError:
        raise ValueError(f"no reporter words for object kind {kind!r}") from None


def noun(kind: str, mode: ReportMode, plural: bool = False) -> str:
    """ "orange cell" / "orange cells" (colours) or "orange crate" / "orange crates" (names)."""
    t = term(kind)
    base = f"{t.look} cell" if mode == "colours" else t.name
    return base + "s" if plural else base


def the(kind: str, mode: ReportMode) -> str:
    """ "the orange cell" or "the orange crate"."""
    return "the " + noun(kind, mode)


def a(kind: str, mode: ReportMode) -> str:
    """ "an orange cell" or "a brown false wall"."""
    word = noun(kind, mode)
    return ("an " if word[0] in "aeiou" else "a ") + word


def fmt_pos(pos: Pos) -> str:
    """(x,y) without spaces, the one coordinate format of every report."""
    return f"({pos[0]},{pos[1]})"


def at(kind: str, pos: Pos, mode: ReportMode) -> str:
    """ "the orange cell at (9,8)"."""
    return f"{the(kind, mode)} at {fmt_pos(pos)}"


def direction_of(src: Pos, dst: Pos) -> int | None:
    """The direction index of a one-cell step from ``src`` to ``dst`` (None if not a step)."""
    delta = (dst[0] - src[0], dst[1] - src[1])
    if delta in vocab.DIRECTION_VECTORS:
        return vocab.DIRECTION_VECTORS.index(delta)
    return None


def times(n: int) -> str:
    """ "once", "twice", "3 times"."""
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def cells_word(n: int) -> str:
    """ "one cell", "4 cells"."""
    return "one cell" if n == 1 else f"{n} cells"


def join_words(items: list[str]) -> str:
    """ "a", "a and b", "a, b and c"."""
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def carried_phrase(kind: str | None, mode: ReportMode) -> str:
    """What the agent carries: "nothing", "a yellow object" (colours) or "a yellow key" (names)."""
    if kind is None:
        return "nothing"
    if mode == "colours":
        return f"a {term(kind).look} object"
    return a(kind, mode)
