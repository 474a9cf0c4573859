"""A cheap guard that keeps the explorer's tests from spending the level's only key for nothing.

A key is used up by the vocabulary's key-crate rules: a crate pushed into the key may absorb it,
a push while carrying it may turn a crate into a key crate and take the key from the agent.
Both are irreversible, and a key crate that can never be moved again opens nothing: along the
one-pass curriculum, ``direct``'s favourable plan on lvl_12 turned the corner crate beside the
frame into the key crate with the only key and ended with no test left, and the fixed order,
on the memory lvl_5 leaves (the key picked up and its door known, nothing about crates and
keys), pushed a crate into the only key first thing.

- :func:`only_key`: where the belief holds exactly one key and the agent carries none.
- :func:`key_risk`: a walk into a colour that may be a crate standing right in front of that
  key (the walk may push the crate into it).
- :func:`key_wedged`: a test that may spend the only key (a push while carrying it, the only
  one; a push of a crate into the only key, or a walk that may make one) after which every
  crate that could hold the key crate is stuck: no line along which it could be pushed onto
  walkable cells (:func:`mobility`, ignoring whether the agent can get behind it).

Cost: a scan of the cells per test instance, and two or three mobility checks.
"""

from __future__ import annotations

from escagent.vocab import CRATE_COLOURS, KEY_COLOUR, WALL_COLOUR

from .believed import CODE, FLOOR, Belief, Model, Move, Push, Situation, Walk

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
    (:func:`key_spent`) into a crate the agent could then push along fewer than two lines
    (:func:`push_sides`), whichever crate takes the key: the mover slid on, or, where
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
    candidates = [(_with(b, slid, m.cell), dest)]
    if cells[dest] != FLOOR:
        stays = bytearray(cells)
        if cells[dest] == _KEY:
            stays[dest] = FLOOR  # the key absorbed, the crate where it was
        else:
            candidates = []  # a crate or a door in the way: the crate does not slide on
            candidates.append((_with(b, bytearray(cells), m.approach), dest))
        candidates.append((_with(b, stays, m.approach), m.cell))
    return all(push_sides(model, after, c) < 2 for after, c in candidates)


def push_sides(model: Model, b: Belief, cell: int) -> int:
    """From how many sides the agent, from where it stands in ``b``, can push the crate at
    ``cell`` into something that may react: the cell behind the crate in its walkable region,
    the cell ahead in the grid and not the frame (grey stops everything)."""
    steps = model.geo.step
    region = model.region(b)
    frame = CODE[WALL_COLOUR]
    count = 0
    for d in range(4):
        ahead, behind = steps[d][cell], steps[(d + 2) % 4][cell]
        if ahead < 0 or behind < 0 or b.cells[ahead] == frame:
            continue
        if region >> (8 * behind) & 1:
            count += 1
    return count


def _with(b: Belief, cells: bytearray, agent: int) -> Belief:
    return Belief(bytes(cells), b.under, agent, None)
