"""A cheap guard that keeps the explorer's tests from spending the level's only key for nothing.

A key is used up by the vocabulary's key-crate rules: a crate pushed into the key may absorb it,
a push while carrying it may turn a crate into a key crate and take the key from the agent.
Both are irreversible, and a key crate that can never be pushed into a door opens nothing:
along the one-pass curriculum, ``direct``'s favourable plan on lvl_12 turned the corner crate
beside the frame into the key crate with the only key and ended with no test left, and the
fixed order, on the memory lvl_5 leaves (the key picked up and its door known, nothing about
crates and keys), pushed a crate into the only key first thing.

- :func:`only_key`: where the belief holds exactly one key and the agent carries none; with
  :func:`key_opens_here` (the memory verified that the key opens a colour present) the fixed
  order of ``direct`` asks a push into it (:func:`absorbs_key`) after every other test.
- :func:`key_risk`: a walk into a colour that may be a crate standing right in front of that
  key (the walk may push the crate into it).
- :func:`key_spent`: a test that may spend the only key (a push while carrying it, the only
  one; a push of a crate into the only key, or a walk that may make one).
- :func:`key_wedged`: such a test after which no crate that could hold the key could ever be
  pushed into a door (:func:`door_feeders`: reverse pushes from every door, optimistic about
  what the key crate does to the crates it is pushed into, pessimistic about the crates in the
  agent's way). lvl_12's corner crate has the frame on its right and, below it, a crate
  that only a push from the corner could carry into the door; the crate of
  ``keycrate_creation/005`` on the grid's top edge, one line from the door, is not wedged.

Cost: a scan of the cells per test instance; for a test that may spend the only key, one or
two reverse floods over the grid. ``direct`` refuses a wedging test (unsafe); the fixed order
keeps the survey's own ranks for these, since refusing there lost generated levels.
"""

from __future__ import annotations

from escagent.vocab import CRATE_COLOURS, GOAL_COLOUR, KEY_COLOUR, WALL_COLOUR

from .believed import CODE, FLOOR, Belief, Model, Move, Push, Situation, Walk
from .spoil import pushable_to

_KEY = CODE[KEY_COLOUR]


def mobility(model: Model, b: Belief, cell: int) -> int:
    """In how many directions the crate at ``cell`` could be pushed onto walkable floor."""
    steps, walkable = model.geo.step, model.walkable
    count = 0
    for d in range(4):
        ahead, behind = steps[d][cell], steps[(d + 2) % 4][cell]
        if ahead >= 0 and behind >= 0 and walkable[b.cells[ahead]] and walkable[b.cells[behind]]:
            count += 1
    return count


def only_key(b: Belief) -> int:
    """The cell of the belief's only key, when it has exactly one and the agent carries none
    (else -1)."""
    if b.carrying is not None:
        return -1
    first = b.cells.find(_KEY)
    return first if first >= 0 and b.cells.find(_KEY, first + 1) < 0 else -1


def key_opens_here(model: Model, b: Belief) -> bool:
    """Whether a verified rule says the key opens a colour present in ``b`` (the level's
    goal may need the key for it)."""
    present = set(b.cells)
    return any(
        what == "opened" and held == KEY_COLOUR and c in CODE and CODE[c] in present
        for (c, held), what in model.k.walks.items()
    )


def absorbs_key(key: Situation) -> bool:
    """A push into the key empty-handed (its outcome may absorb the key into the crate)."""
    return isinstance(key, Push) and key.target == KEY_COLOUR and key.carrying is None


def _may_be_crate(model: Model, c: str) -> bool:
    return c in model.k.pushable or (c in CRATE_COLOURS and model.k.walk(c, None) is None)


def key_risk(model: Model, key: Situation, b: Belief, m: Move, key_cell: int) -> bool:
    """Whether the walk test ``key`` at ``m`` may push a crate into the only key at
    ``key_cell``: a walk into a colour that may be a crate whose cell beyond, in the walk's
    direction, is the key."""
    if not isinstance(key, Walk) or not _may_be_crate(model, key.target):
        return False
    return model.geo.step[m.d][m.cell] == key_cell


def key_spent(model: Model, key: Situation, b: Belief, m: Move) -> bool:
    """Whether the test ``key`` at ``m`` from ``b`` may spend the level's only key: a push while
    carrying it with no other key in the level, a push into the only key empty-handed, or a
    walk that may push a crate into it (:func:`key_risk`)."""
    if isinstance(key, Push) and key.carrying == KEY_COLOUR:
        return b.cells.find(_KEY) < 0
    cell = only_key(b)
    if cell < 0:
        return False
    if isinstance(key, Push):
        return key.target == KEY_COLOUR and model.geo.step[m.d][m.cell] == cell
    return key_risk(model, key, b, m, cell)


def key_wedged(model: Model, key: Situation, b: Belief, m: Move) -> bool:
    """Whether the test ``key`` at ``m`` from ``b`` may spend the level's only key
    (:func:`key_spent`) into a crate from which no push could ever carry it into a door
    (:func:`door_feeders`), whichever crate takes the key: the mover slid on, or, where
    something stands in its way, the mover where it stands (the key it was pushed into
    gone) or the crate it was pushed into."""
    if not key_spent(model, key, b, m):
        return False
    dest = model.geo.step[m.d][m.cell]
    if dest < 0:
        return False
    cells = b.cells
    slid = bytearray(cells)
    slid[dest], slid[m.cell] = cells[m.cell], b.under[m.cell]
    candidates = [(bytes(slid), dest)]
    if cells[dest] != FLOOR:
        stays = bytearray(cells)
        if cells[dest] == _KEY:
            stays[dest] = FLOOR  # the key absorbed, the crate where it was
        else:
            candidates = [(cells, dest)]  # a crate or a door in the way: nothing slides on
        candidates.append((bytes(stays), m.cell))
    return not any(c in door_feeders(model, after) for after, c in candidates)


def door_feeders(model: Model, cells: bytes) -> set[int]:
    """The cells from which a key crate could be pushed, over one or more pushes, into a
    *door*: a cell of a colour the agent cannot walk on that is neither a crate (or may be
    one), the frame (grey), the goal nor the key. Each push needs the agent on a walkable
    cell behind the crate, and moves it onto walkable floor, or into a door, or into another
    crate (optimistically: the key crate may make that one a key crate, as duplication does).
    Where the agent can get to is ignored, and crates count as staying where they are."""
    walkable = model.walkable
    crate = {CODE[c] for c in CRATE_COLOURS} | {CODE[c] for c in model.k.pushable}
    skip = crate | {FLOOR, CODE[WALL_COLOUR], CODE[GOAL_COLOUR], _KEY}
    doors = [i for i, v in enumerate(cells) if v not in skip and not walkable[v]]
    stand = [bool(walkable[v]) for v in cells]
    carry = [bool(walkable[v]) or v in crate for v in cells]
    return pushable_to(model, doors, carry, stand)
