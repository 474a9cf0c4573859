"""Gold rule sets: what each built-in level is about, in the rule vocabulary.

A level's gold set is derived from its objects and the dynamics, plus the mechanisms the thesis
designed it around (its ``discoveries`` tags), so the same function serves every built-in level
and any crafted one:

* every colour present gets its identity rule: ``blocks(grey)``, ``goal(green)``,
  ``passable(brown)``, ``pushable(orange)``, ``pushable(purple)``, ``passable(pink)``,
  ``blocks(blue)``, ``pickup(yellow)``, ``blocks(cyan)``;
* a key with a key door: ``opens(carrying yellow, cyan)``; two keys or more:
  ``blocks(carrying yellow, yellow)`` (one key at a time);
* crates, a button and button doors: ``push(orange onto pink)``, the door rules
  ``push(orange onto pink) -> blue disappears`` (``push(orange onto last pink) -> blue
  disappears`` with two buttons or more: covering one of them opens nothing) and ``push(orange off
  pink) -> blue reappears``;
  when no crate can reach a button without crossing brown cells, ``push(orange onto brown)``;
* ``keycrate_creation``: a crate absorbs a key, the carried key goes into a crate pushed into
  another, a key crate is pushed and unlocks a key door;
* ``keycrate_duplication``: a key crate pushed into an orange crate makes it a key crate.

Every gold rule holds (:func:`escagent.memory.truth.holds`); the tests also compare the sets with
the thesis' gold NLWM statements for its levels.
"""

from __future__ import annotations

from pathlib import Path

from escagent.levels import Discovery, Level, load_level

from escagent import vocab

from .rules import Rule, parse_rule, render_text, sort_rules

_IDENTITY: dict[str, str] = {
    "w": "blocks(grey)",
    "g": "goal(green)",
    "f": "passable(brown)",
    "c": "pushable(orange)",
    "K": "pushable(purple)",
    "p": "passable(pink)",
    "d": "blocks(blue)",
    "D": "blocks(blue)",
    "k": "pickup(yellow)",
    "t": "blocks(cyan)",
}
_BUTTONS = (
    "push(orange onto pink)",
    "push(orange onto pink) -> blue disappears",
    "push(orange off pink) -> blue reappears",
)
_LAST_BUTTON = "push(orange onto last pink) -> blue disappears"
_TAGS: dict[Discovery, tuple[str, ...]] = {
    Discovery.KEYCRATE_CREATION: (
        "push(orange into yellow) -> orange becomes purple, yellow disappears",
        "push(orange into orange, carrying yellow) -> orange becomes purple, agent loses yellow",
        "pushable(purple)",
        "push(purple into cyan) -> purple becomes orange, cyan disappears",
    ),
    Discovery.KEYCRATE_DUPLICATION: (
        "push(purple into orange) -> orange becomes purple",
        "pushable(purple)",
    ),
}


def _as_level(level: str | Path | Level) -> Level:
    return level if isinstance(level, Level) else load_level(level)


def _letters(level: Level) -> dict[str, int]:
    counts: dict[str, int] = {}
    for row in level.grid:
        for ch in row:
            counts[ch] = counts.get(ch, 0) + 1
    if level.random_goal is not None:
        counts["g"] = counts.get("g", 0) + 1
    return counts


def level_colours(level: str | Path | Level) -> frozenset[str]:
    """Colours that appear in the level, at the start or later: key crates (purple) where a crate
    can meet a key, orange where a key crate can turn back."""
    lv = _as_level(level)
    letters = _letters(lv)
    out = {vocab.COLOUR_OF_LETTER[ch] for ch in letters if ch != vocab.EMPTY_LETTER}
    if "c" in letters and "k" in letters:
        out.add(vocab.KEY_CRATE_COLOUR)
    if "K" in letters:
        out.add(vocab.CRATE_COLOUR)
    return frozenset(out)


def gold_rules(level: str | Path | Level) -> list[Rule]:
    """The gold rule set of ``level`` (a name, path or Level), in world-model order."""
    lv = _as_level(level)
    letters = _letters(lv)
    texts = {_IDENTITY[ch] for ch in letters if ch in _IDENTITY}
    if "k" in letters and "t" in letters:
        texts.add("opens(carrying yellow, cyan)")
    if letters.get("k", 0) >= 2:
        texts.add("blocks(carrying yellow, yellow)")
    if "c" in letters and "p" in letters and ("d" in letters or "D" in letters):
        texts.update(_BUTTONS)
        if letters["p"] >= 2:  # covering one button of several opens nothing: the last one does
            texts.discard(_BUTTONS[1])
            texts.add(_LAST_BUTTON)
        if "f" in letters and _button_needs_brown(lv):
            texts.add("push(orange onto brown)")
    for tag in lv.discoveries:
        texts.update(_TAGS.get(tag, ()))
    return sort_rules({parse_rule(t) for t in texts})


def _button_needs_brown(level: Level) -> bool:
    """True when no crate can reach a button over cells other than brown (a flood fill over the
    cells a crate slides onto, brown excluded)."""
    grid = level.grid
    free = {".", "p", "D", "g"}
    seen: set[tuple[int, int]] = set()
    todo = level.cells("c") + level.cells("K")
    while todo:
        x, y = todo.pop()
        if (x, y) in seen:
            continue
        seen.add((x, y))
        if grid[y][x] == "p":
            return False
        for dx, dy in vocab.DIRECTION_VECTORS:
            nx, ny = x + dx, y + dy
            if 0 <= ny < len(grid) and 0 <= nx < len(grid[0]) and grid[ny][nx] in free:
                todo.append((nx, ny))
    return True


def gold_text(level: str | Path | Level) -> str:
    """The gold rule set rendered like a world model."""
    return render_text(gold_rules(level))
