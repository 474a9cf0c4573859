"""A cheap, pessimistic guard that keeps the explorer's tests from losing the crates a level needs.

Crate-and-button levels are lost by moves nobody can undo: the only crate walked into against a
wall, or pushed next to the button door on the way to a test of that door (issue 13: most of
the survey's failures on the generated ``crate_button`` sets). :class:`CrateGuard` is built
once per test search from the belief it starts in. It marks the *live* cells: those from which
a crate could still be pushed onto a button, by reverse pushes from every button over cells
that are free for sure (floor, buttons, crates, which can move away, open doors other than the
button door's, and colours the memory verified passable; every other colour, unknown ones
included, counts as a wall, and so does the button door, open or shut: it may close once the
crate leaves its button). A state is *spoiled* when fewer crates stand on live cells than the
level has buttons, or than stood there at the start, whichever is fewer (a level whose crates
are already out of reach under this pessimistic view is not made worse by moving them).

It is used two ways by :class:`escagent.planning.probes.TestOrder`: as a search prune (predicted
pushes on the way to a test) and on the test itself (a walk into a colour that may be a crate, or
a push into the floor, is simulated with the outcome that moves the crate one cell; an instance
after which the state is spoiled is not planned, so the search takes another side of the crate,
or another crate). Cost: one reverse flood over the grid per test search, and a count of live
crates per state (a mask and a popcount).
"""

from __future__ import annotations

from escagent.vocab import BUTTON_COLOUR, CRATE_COLOURS, DOOR_COLOUR, WALL_COLOUR

from .believed import CODE, FLOOR, VANISHED, Belief, Model, Move, Push, Situation, Walk, colour


class CrateGuard:
    """Live cells and the number of crates the tests must keep on them (see the module
    docstring); build it with :meth:`of`, which gives None when the level has no button."""

    def __init__(self, model: Model, start: Belief, buttons: list[int]) -> None:
        self.model = model
        k = model.k
        #: Colours that are crates, or may be (a crate colour of the vocabulary nobody walked into).
        self.crates = set(k.pushable) | {c for c in CRATE_COLOURS if k.walk(c, None) is None}
        table = bytearray(256)
        for c in self.crates:
            table[CODE[c]] = 1
        self.crate_table = bytes(table)
        self.start, self.buttons = start, buttons
        self._freed: dict[int, int] = {}
        live = _live_cells(model, start, buttons, self.crates)
        self.live_mask = sum(1 << (8 * i) for i in live)
        self.need = min(len(buttons), self.alive(start.cells))

    @classmethod
    def of(cls, model: Model, start: Belief) -> CrateGuard | None:
        pink = CODE[BUTTON_COLOUR]
        buttons = [i for i in range(len(start.cells)) if pink in (start.cells[i], start.under[i])]
        return cls(model, start, buttons) if buttons else None

    def alive(self, cells: bytes, live: int | None = None) -> int:
        """How many crates stand on live cells (``live``: another live mask)."""
        crates = int.from_bytes(cells.translate(self.crate_table), "little")
        return (crates & (self.live_mask if live is None else live)).bit_count()

    def spoiled(self, b: Belief) -> bool:
        """Fewer live crates than the guard keeps (a search prune)."""
        return self.alive(b.cells) < self.need

    def test_ok(self, key: Situation, b: Belief, m: Move) -> bool:
        """Whether the test ``key`` at ``m`` keeps the crates live under its outcome that moves
        the crate one cell on: a walk into a colour that may be a crate pushes it onto the floor
        beyond; a push into the floor slides it there; a push into another colour (not the
        button, whose cell is live, nor grey, the frame, which stops everything) takes that
        colour's cell, which is then judged as floor."""
        if isinstance(key, Walk):
            if key.target not in self.crates:
                return True
        elif not isinstance(key, Push) or key.target in (BUTTON_COLOUR, WALL_COLOUR):
            return True
        dest = self.model.geo.step[m.d][m.cell]
        if dest < 0 or (b.cells[dest] != FLOOR and not isinstance(key, Push)):
            return True  # nothing to slide onto: the crate stays
        cells = bytearray(b.cells)
        cells[dest], cells[m.cell] = cells[m.cell], b.under[m.cell]
        live = self.live_mask if b.cells[dest] == FLOOR else self._live_with(dest)
        return self.alive(bytes(cells), live) >= self.need

    def _live_with(self, cell: int) -> int:
        """The live mask with ``cell`` taken as floor (cached per cell)."""
        if cell not in self._freed:
            live = _live_cells(self.model, self.start, self.buttons, self.crates, cell)
            self._freed[cell] = sum(1 << (8 * i) for i in live)
        return self._freed[cell]


def _live_cells(
    model: Model, start: Belief, buttons: list[int], crates: set[str], freed: int = -1
) -> set[int]:
    """Cells from which a crate can be pushed onto a button over surely-free cells (and
    ``freed``, a cell taken as floor)."""
    k = model.k
    free_codes = {FLOOR, CODE[BUTTON_COLOUR]} | {CODE[c] for c in crates}
    free_codes |= {code for c, code in CODE.items() if k.passable(c)}
    free_codes |= {VANISHED + code for c, code in CODE.items() if c != DOOR_COLOUR}
    n = len(start.cells)
    free = [start.cells[i] in free_codes for i in range(n)]
    for i in range(n):  # a cell whose colour is only remembered under a crate is the floor it shows
        if start.under[i] and colour(start.under[i]) not in (None, BUTTON_COLOUR) and free[i]:
            free[i] = start.under[i] in free_codes
    if freed >= 0:
        free[freed] = True
    return pushable_to(model, buttons, free)


def pushable_to(
    model: Model, targets: list[int], free: list[bool], stand: list[bool] | None = None
) -> set[int]:
    """The cells a crate could be pushed from onto one of ``targets``: reverse pushes from every
    target, each needing the crate's cell to be ``free`` and the pushing agent's cell to be
    ``stand`` (default: ``free`` too)."""
    stand = free if stand is None else stand
    steps = model.geo.step
    live = set(targets)
    todo = list(targets)
    while todo:
        t = todo.pop()
        for d in range(4):
            back = (d + 2) % 4
            c = steps[back][t]  # the crate came from c, pushed in direction d
            a = steps[back][c] if c >= 0 else -1  # by an agent standing at a
            if c < 0 or a < 0 or c in live or not free[c] or not stand[a]:
                continue
            live.add(c)
            todo.append(c)
    return live
