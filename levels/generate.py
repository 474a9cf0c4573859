"""A generator of solvable EscGridEnv levels: every level is oracle-solved, its optimum proven,
and every requested mechanic shown necessary.

Layout. The grid (any size from 8 x 8 to 22 x 22, square or not) is cut along its longer side into
rooms by full-height walls; each wall has one **gate**, one per requested mechanic, in random order:

* ``false_wall``: the gate is one to three brown false-wall cells in a grey wall;
* ``crate_button``: a blue button door; one or two pink buttons and as many crates in the room
  before it;
* ``key_keydoor``: a cyan key door; a yellow key in the room before it or an earlier one;
* ``keycrate_creation``: a cyan key door at the end of a one-cell-wide pocket walled on both
  sides that holds a crate, possibly a free cell, and a key just before the door: the agent can
  never reach the door or the key; the crate must absorb the key and unlock the door;
* ``keycrate_duplication``: a cyan key door with an orange crate in front of it, walled on one
  side, and a key crate (purple) on the other side that can only be pushed into the orange crate:
  the orange crate must be made a key crate and pushed into the door. With ``keycrate_creation``
  as well, the second crate starts orange and a key lies in the open: the agent carries the key
  into it, then duplicates (the design of the thesis' lvl_12).

The agent starts in the first room (cell and facing drawn), the goal lies in the last; distractors
(grey walls, brown cells, crates, and keys where keys matter) are scattered over the rooms. The
whole layout is then transposed and mirrored at random (the dynamics are the same in every
direction).

Verification (:func:`verify`). The oracle (:mod:`escagent.planning.search`) must find a plan and
prove it shortest within a budget of object configurations; the optimum is written to the file
(``optimal_steps: N``) and must lie within ``min_steps..max_steps``. Then, for each requested
mechanic, the level with that mechanic made **inert** must be proven unsolvable within the level's
step limit (every reachable state searched):

* ``false_wall``: every brown cell becomes a grey wall;
* ``crate_button``: every button door becomes a grey wall (it never opens);
* ``key_keydoor``: walking into a key door while carrying a key is blocked;
* ``keycrate_creation``: a crate never absorbs a key, nor takes the carried key when pushed into
  another crate (pushes that would do so are blocked);
* ``keycrate_duplication``: a key crate pushed into an orange crate is blocked.

Each proof first floods every reachable state without depth layers
(:func:`escagent.planning.reach.reaches_goal`, far cheaper); only when that reaches a goal or
exceeds the budget does the exact bounded search decide, so the answer is the exact search's.

A level whose optimum or necessity the oracle cannot prove within the budget is dropped and
counted (:class:`GenerateReport` ``rejected``), never written.

Splits (:func:`split_of`). A layout's **signature** is its grid cropped to the bounding box of its
objects, so two layouts equal up to translation have the same signature. ``test`` levels are the
layouts whose signature hash falls in one quarter of the hash space, ``train`` levels the others,
and thesis layouts are excluded from both, so no test layout can equal a training layout or a
thesis layout up to translation, whatever the seeds; the two splits also draw from disjoint seed
streams (``SeedSequence([seed, split, draw])``). Everything is deterministic from the seed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np

from .load import load_level
from .loader import Discovery, Level, builtin_names, parse_level

Split = Literal["train", "test"]
SPLITS: tuple[Split, ...] = ("train", "test")
_SPLIT_CODE = {"train": 0, "test": 1}
#: The test split holds the layouts whose signature hash is 0 modulo this.
TEST_MODULUS = 4
MIN_SIDE, MAX_SIDE = 8, 22
#: Default budget of the oracle (object configurations touched by one exact search).
DEFAULT_BUDGET = 20_000
#: Step limit written to every generated level (the thesis' levels use the same).
EPISODE_STEPS = 1000

Grid = list[list[str]]
Pos = tuple[int, int]


class GenerateError(ValueError):
    """A generator request that cannot be met (bad size, mechanics, ...); says what to change."""


@dataclass(frozen=True)
class Spec:
    """What to generate: mechanics, size, split and the bounds on the proven optimum."""

    mechanics: tuple[Discovery, ...]
    width: int = 12
    height: int = 12
    split: Split = "train"
    min_steps: int = 1
    max_steps: int | None = None
    distractors: bool = True
    budget: int = DEFAULT_BUDGET

    def __post_init__(self) -> None:
        problems = []
        if not self.mechanics:
            problems.append("give at least one mechanic")
        if len(set(self.mechanics)) != len(self.mechanics):
            problems.append("a mechanic is given twice")
        for side, value in (("width", self.width), ("height", self.height)):
            if not MIN_SIDE <= value <= MAX_SIDE:
                problems.append(f"{side} {value} is outside {MIN_SIDE}..{MAX_SIDE}")
        if self.split not in SPLITS:
            problems.append(f"split {self.split!r} is not one of {', '.join(SPLITS)}")
        if self.min_steps < 0 or (self.max_steps is not None and self.max_steps < self.min_steps):
            problems.append(f"steps range {self.min_steps}..{self.max_steps} is empty")
        if problems:
            raise GenerateError("cannot generate: " + "; ".join(problems))
        need = minimum_length(self.mechanics)
        if max(self.width, self.height) < need:
            raise GenerateError(
                f"cannot generate {'+'.join(m.value for m in self.mechanics)} on "
                f"{self.width}x{self.height}: its gates need a side of at least {need} cells; "
                "ask for a larger size or fewer mechanics"
            )


@dataclass
class GenerateReport:
    """What :func:`generate` made and what it dropped (reason -> count)."""

    levels: list[Level]
    draws: int
    rejected: Counter[str] = field(default_factory=Counter)
    seconds: float = 0.0


# ----------------------------------------------------------------------------- gates
@dataclass(frozen=True)
class _Gate:
    kind: str  # false_wall, crate_button, key_keydoor, creation, duplication, keycrate
    depth: int = 0  # free cells in a creation pocket

    @property
    def room_min(self) -> int:
        """Columns the room before this gate needs."""
        return {"crate_button": 3, "creation": 3 + self.depth}.get(
            self.kind, 3 if self.kind in ("duplication", "keycrate") else 2
        )


def _gates(mechanics: Sequence[Discovery], rng: np.random.Generator | None) -> list[_Gate]:
    kinds = [m.value for m in mechanics]
    creation = "keycrate_creation" in kinds
    duplication = "keycrate_duplication" in kinds
    gates = [_Gate(k) for k in kinds if k in ("false_wall", "crate_button", "key_keydoor")]
    if creation and duplication:
        gates.append(_Gate("keycrate"))
    elif creation:
        gates.append(_Gate("creation", int(rng.integers(0, 2)) if rng is not None else 0))
    elif duplication:
        gates.append(_Gate("duplication"))
    if rng is not None:
        gates = [gates[i] for i in rng.permutation(len(gates))]
    return gates


def minimum_length(mechanics: Sequence[Discovery]) -> int:
    """The shortest long side that fits the gates of ``mechanics`` (rooms plus walls)."""
    gates = _gates(mechanics, None)
    return sum(g.room_min for g in gates) + 1 + len(gates)


# ----------------------------------------------------------------------------- layout
class _Layout:
    """A level being built in its canonical frame: ``length`` columns, ``rows`` rows."""

    def __init__(self, length: int, rows: int, rng: np.random.Generator) -> None:
        self.length, self.rows, self.rng = length, rows, rng
        self.grid: Grid = [["."] * length for _ in range(rows)]
        self.keep: set[Pos] = set()  # cells that must stay empty floor

    def inside(self, x: int, y: int) -> bool:
        return 0 <= x < self.length and 0 <= y < self.rows

    def put(self, x: int, y: int, letter: str) -> None:
        if self.inside(x, y):
            self.grid[y][x] = letter

    def free_cells(self, x0: int, x1: int, y0: int = 0, y1: int | None = None) -> list[Pos]:
        y1 = self.rows - 1 if y1 is None else y1
        return [
            (x, y)
            for y in range(y0, y1 + 1)
            for x in range(x0, x1 + 1)
            if self.grid[y][x] == "." and (x, y) not in self.keep
        ]

    def pick(self, cells: list[Pos]) -> Pos | None:
        return cells[int(self.rng.integers(len(cells)))] if cells else None

    def place(self, letter: str, x0: int, x1: int, *, interior: bool = False) -> bool:
        """Put ``letter`` on a random free cell of columns ``x0..x1`` (``interior``: away from the
        grid's top and bottom rows)."""
        cells = self.free_cells(x0, x1, 1, self.rows - 2) if interior else []
        spot = self.pick(cells or self.free_cells(x0, x1))
        if spot is None:
            return False
        self.put(*spot, letter)
        return True


def _build(spec: Spec, rng: np.random.Generator) -> tuple[tuple[str, ...], Pos, int] | None:
    """One random layout (grid, start, direction), or None when the draw left no room."""
    transpose = spec.height > spec.width
    length, rows = (spec.height, spec.width) if transpose else (spec.width, spec.height)
    gates = _gates(spec.mechanics, rng)
    mins = [g.room_min for g in gates] + [1]
    extra = length - sum(mins) - len(gates)
    if extra < 0:
        return None
    widths = [
        m + int(e)
        for m, e in zip(mins, rng.multinomial(extra, [1 / len(mins)] * len(mins)), strict=True)
    ]
    lay = _Layout(length, rows, rng)
    rooms: list[tuple[int, int]] = []
    x = 0
    for i, w in enumerate(widths):
        rooms.append((x, x + w - 1))
        x += w
        if i < len(gates):
            for y in range(rows):
                lay.put(x, y, "w")
            x += 1
    for i, gate in enumerate(gates):
        if not _GATE_BUILDERS[gate.kind](lay, gate, rooms[i], rooms[i][1] + 1, rooms):
            return None
    goal_room, start_room = rooms[-1], rooms[0]
    if not lay.place("g", *goal_room):
        return None
    start = lay.pick(lay.free_cells(*start_room))
    if start is None:
        return None
    lay.keep.add(start)
    if spec.distractors:
        palette = ["w", "w", "f", "c"]
        if any(g.kind in ("key_keydoor", "creation", "keycrate") for g in gates):
            palette.append("k")
        for _ in range(int(rng.integers(0, max(1, length * rows // 30) + 1))):
            room = rooms[int(rng.integers(len(rooms)))]
            lay.place(palette[int(rng.integers(len(palette)))], *room)
    grid = [list(r) for r in lay.grid]
    sx, sy = start
    if transpose:
        grid = [list(col) for col in zip(*grid, strict=True)]
        sx, sy = sy, sx
    if rng.integers(2):
        grid = [row[::-1] for row in grid]
        sx = len(grid[0]) - 1 - sx
    if rng.integers(2):
        grid = grid[::-1]
        sy = len(grid) - 1 - sy
    return tuple("".join(r) for r in grid), (sx, sy), int(rng.integers(4))


def _gate_row(lay: _Layout, lo: int = 0, hi: int | None = None) -> int:
    hi = lay.rows - 1 if hi is None else hi
    return int(lay.rng.integers(lo, hi + 1))


def _false_wall(lay: _Layout, gate: _Gate, room: tuple[int, int], c: int, rooms: list) -> bool:
    run = int(lay.rng.integers(1, 4))
    r = _gate_row(lay, 0, lay.rows - run)
    for y in range(r, r + run):
        lay.put(c, y, "f")
    return True


def _crate_button(lay: _Layout, gate: _Gate, room: tuple[int, int], c: int, rooms: list) -> bool:
    r = _gate_row(lay)
    lay.put(c, r, "d")
    lay.keep.update({(c - 1, r), (c + 1, r)})
    a, b = room
    buttons = 2 if (b - a + 1) * lay.rows >= 24 and lay.rng.random() < 0.4 else 1
    inner = (a + 1, b - 1) if b - a >= 2 else (a, b)
    return all(
        lay.place("p", a, b) and lay.place("c", *inner, interior=True) for _ in range(buttons)
    )


def _key_keydoor(lay: _Layout, gate: _Gate, room: tuple[int, int], c: int, rooms: list) -> bool:
    r = _gate_row(lay)
    lay.put(c, r, "t")
    lay.keep.update({(c - 1, r), (c + 1, r)})
    index = rooms.index(room)
    home = rooms[int(lay.rng.integers(index + 1))] if lay.rng.random() < 0.3 else room
    return lay.place("k", *home)


def _creation(lay: _Layout, gate: _Gate, room: tuple[int, int], c: int, rooms: list) -> bool:
    r = _gate_row(lay)
    lay.put(c, r, "t")
    depth = gate.depth
    lay.put(c - 1, r, "k")
    for x in range(c - 1 - depth, c - 1):
        lay.keep.add((x, r))
    crate_x = c - 2 - depth
    lay.put(crate_x, r, "c")
    for x in range(crate_x, c):
        lay.put(x, r - 1, "w")
        lay.put(x, r + 1, "w")
    lay.keep.update({(crate_x - 1, r), (c + 1, r)})
    return crate_x - 1 >= room[0]


def _duplication(lay: _Layout, gate: _Gate, room: tuple[int, int], c: int, rooms: list) -> bool:
    side = 1 if lay.rng.integers(2) else -1
    r = _gate_row(lay, 2, lay.rows - 1) if side < 0 else _gate_row(lay, 0, lay.rows - 3)
    lay.put(c, r, "t")
    lay.put(c - 1, r, "c")
    lay.put(c - 1, r - side, "w")
    lay.put(c - 1, r + side, "c" if gate.kind == "keycrate" else "K")
    lay.keep.update({(c - 1, r + 2 * side), (c - 2, r), (c + 1, r)})
    if gate.kind == "keycrate":
        index = rooms.index(room)
        home = rooms[int(lay.rng.integers(index + 1))] if lay.rng.random() < 0.3 else room
        return lay.place("k", *home)
    return True


_GATE_BUILDERS = {
    "false_wall": _false_wall,
    "crate_button": _crate_button,
    "key_keydoor": _key_keydoor,
    "creation": _creation,
    "duplication": _duplication,
    "keycrate": _duplication,
}


# ----------------------------------------------------------------------------- signatures
def signature(grid: Sequence[str]) -> str:
    """A layout's identity up to translation: its grid cropped to the bounding box of its
    objects, hashed."""
    cells = [(x, y) for y, row in enumerate(grid) for x, ch in enumerate(row) if ch != "."]
    if not cells:
        return hashlib.sha256(b"").hexdigest()
    xs, ys = [x for x, _ in cells], [y for _, y in cells]
    crop = "\n".join(row[min(xs) : max(xs) + 1] for row in grid[min(ys) : max(ys) + 1])
    return hashlib.sha256(crop.encode()).hexdigest()


def split_of(grid: Sequence[str]) -> Split:
    """The split a layout belongs to, from its signature alone."""
    return "test" if int(signature(grid)[:12], 16) % TEST_MODULUS == 0 else "train"


@lru_cache(maxsize=1)
def thesis_signatures() -> frozenset[str]:
    """Signatures of the thesis' built-in layouts (never generated)."""
    return frozenset(signature(load_level(n).grid) for n in builtin_names())


# ----------------------------------------------------------------------------- verification
_INERT_GRID = {"false_wall": ("f", "w"), "crate_button": ("d", "w")}
_INERT_RULE = {
    "key_keydoor": "key_door",
    "keycrate_creation": "key_crate",
    "keycrate_duplication": "duplicate",
}


def inert_world(level: Level, mechanic: Discovery) -> tuple[object, object]:
    """The (world, state) of ``level`` with ``mechanic`` made inert (see the module docstring)."""
    from escagent.planning.simulator import World

    grid = level.grid
    if mechanic.value in _INERT_GRID:
        old, new = _INERT_GRID[mechanic.value]
        grid = tuple(row.replace(old, new) for row in grid)
    world = World.from_grid(grid, max_steps=level.max_steps)
    if mechanic.value in _INERT_RULE:
        world = dataclasses.replace(world, inert=frozenset({_INERT_RULE[mechanic.value]}))
    return world, _initial(world, level)


def _initial(world: object, level: Level) -> object:
    x, y = level.start
    return world.initial_state(  # type: ignore[attr-defined]
        (x, y, level.direction), crates=level.cells("c"), key_crates=level.cells("K")
    )


def verify(level: Level, budget: int = DEFAULT_BUDGET) -> tuple[int | None, str]:
    """(proven optimum, "") when ``level`` is solvable with a proven optimum and each of its
    ``discoveries`` is necessary; else (None, the reason it fails)."""
    from escagent.planning.reach import reaches_goal
    from escagent.planning.search import BudgetExceeded, Search
    from escagent.planning.simulator import World

    world = World.from_grid(level.grid, max_steps=level.max_steps)
    search = Search(world)
    plan = search.solve(_initial(world, level), max_configs=budget, beam=1)  # type: ignore[arg-type]
    if not plan.solved:
        return None, "unsolvable" if plan.optimal else "unsolved within the budget"
    if not plan.optimal:
        return None, "optimum not proven within the budget"
    cheap_first = sorted(level.discoveries, key=lambda m: m.value not in _INERT_GRID)
    for mechanic in cheap_first:
        w2, s2 = inert_world(level, mechanic)
        same = mechanic.value in _INERT_RULE  # only an interaction is off: same layout
        inert = Search(w2, tables_from=search if same else None)  # type: ignore[arg-type]
        try:
            # no goal among every reachable state (fewer than the budget): what the exact search
            # below would conclude, in a fraction of its time
            if not reaches_goal(inert, s2, max_configs=budget)[0]:  # type: ignore[arg-type]
                continue
        except BudgetExceeded:
            pass
        try:
            found, _, _ = inert.bounded(s2, level.max_steps, max_configs=budget)  # type: ignore[arg-type]
        except BudgetExceeded:
            return None, f"{mechanic.value} necessity not proven within the budget"
        if found is not None:
            return None, f"{mechanic.value} not necessary"
    return plan.steps, ""


# ----------------------------------------------------------------------------- generation
def draw(spec: Spec, seed: int, index: int, name: str = "") -> tuple[Level | None, str]:
    """Candidate ``index`` of the stream ``(seed, split)``: (verified level, "") or (None, why
    it was dropped)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, _SPLIT_CODE[spec.split], index]))
    built = _build(spec, rng)
    if built is None:
        return None, "no room for the gates"
    grid, start, direction = built
    if signature(grid) in thesis_signatures():
        return None, "a thesis layout"
    if split_of(grid) != spec.split:
        return None, f"a {split_of(grid)}-split layout"
    mechs = ",".join(m.value for m in spec.mechanics)
    level = Level(
        name=name or f"gen-{spec.split}-s{seed}-{index}",
        description=(
            f"generated: {mechs} on {spec.width}x{spec.height}, split {spec.split}, seed {seed}, "
            f"draw {index}"
        ),
        grid=grid,
        start=start,
        direction=direction,
        max_steps=EPISODE_STEPS,
        discoveries=spec.mechanics,
    )
    steps, why = verify(level, spec.budget)
    if steps is None:
        return None, why
    if steps < spec.min_steps or (spec.max_steps is not None and steps > spec.max_steps):
        return None, "optimum outside the steps range"
    level = level.model_copy(update={"optimal_steps": steps})
    return parse_level(level.to_text(), source=level.name), ""


def _draw_batch(spec: Spec, seed: int, indices: list[int]) -> list[tuple[Level | None, str]]:
    return [draw(spec, seed, i) for i in indices]


def candidates(
    spec: Spec, seed: int, name_prefix: str = "", workers: int = 1
) -> Iterator[tuple[Level | None, str]]:
    """Every draw of the stream, verified, in draw order (endless); accepted levels are named
    ``<prefix>000``, ``<prefix>001``, ... ``workers`` > 1 verifies draws in that many processes;
    the result is the same."""
    accepted = 0

    def named(level: Level | None) -> Level | None:
        nonlocal accepted
        if level is None:
            return None
        level = parse_level(
            level.model_copy(update={"name": f"{name_prefix}{accepted:03d}"}).to_text(),
            source=f"{name_prefix}{accepted:03d}",
        )
        accepted += 1
        return level

    if workers <= 1:
        index = 0
        while True:
            level, why = draw(spec, seed, index)
            yield named(level), why
            index += 1
    from concurrent.futures import ProcessPoolExecutor

    batch = 4
    with ProcessPoolExecutor(workers) as pool:
        start = 0
        while True:
            chunks = [
                list(range(start + k * batch, start + (k + 1) * batch)) for k in range(workers)
            ]
            start += workers * batch
            futures = [pool.submit(_draw_batch, spec, seed, chunk) for chunk in chunks]
            for future in futures:
                for level, why in future.result():
                    yield named(level), why


def generate(
    spec: Spec,
    count: int,
    seed: int,
    *,
    name_prefix: str = "",
    max_draws: int | None = None,
    workers: int = 1,
) -> GenerateReport:
    """``count`` verified levels of ``spec`` from ``seed`` (names ``<prefix>000``, ...); stops
    after ``max_draws`` candidates (default ``200 * count + 200``) with what it has. The levels
    depend on ``spec`` and ``seed`` only, not on ``workers``."""
    started = time.perf_counter()
    limit = max_draws if max_draws is not None else 200 * count + 200
    report = GenerateReport(levels=[], draws=0)
    stream = candidates(spec, seed, name_prefix, workers)
    try:
        for level, why in stream:
            report.draws += 1
            if level is None:
                report.rejected[why] += 1
            else:
                report.levels.append(level)
            if len(report.levels) >= count or report.draws >= limit:
                break
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()
    report.seconds = time.perf_counter() - started
    return report


def parse_mechanics(text: str) -> tuple[Discovery, ...]:
    """``"false_wall,crate_button"`` -> mechanics (GenerateError naming the known ones)."""
    names = [p.strip() for p in text.split(",") if p.strip()]
    known = [d.value for d in Discovery]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise GenerateError(f"unknown mechanics {bad or [text]}; known: {', '.join(known)}")
    return tuple(Discovery(n) for n in names)


def parse_size(text: str) -> tuple[int, int]:
    """``"12x12"`` -> (12, 12)."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.strip().isdigit() or not h.strip().isdigit():
        raise GenerateError(f"size {text!r}: expected WIDTHxHEIGHT, e.g. 12x12 or 16x10")
    return int(w), int(h)


__all__ = [
    "DEFAULT_BUDGET",
    "SPLITS",
    "GenerateError",
    "GenerateReport",
    "Spec",
    "candidates",
    "draw",
    "generate",
    "inert_world",
    "minimum_length",
    "parse_mechanics",
    "parse_size",
    "signature",
    "split_of",
    "thesis_signatures",
    "verify",
]
