"""``explorer``: the LLM-free floor for discovery. It tests every unknown interaction, then solves.

It perceives colours only (the grid as colours, what it remembers under crates, what it carries)
and believes only the verified rules of its memory (:class:`escagent.memory.Memory`; a private
in-memory one unless ``memory_db`` is given). Each round it searches its believed world
(:mod:`.explorer_world`) for the cheapest plan, over interactions the memory predicts, that ends
in an interaction it cannot predict (a test): walking into an unknown colour, pushing a pushable
colour into each kind of neighbour, pushing it onto and off a button, carrying a picked-up object
into things. It walks with the path planner (:func:`escagent.planning.paths.plan_path`), lets the
memory verify what happened, and replans. When nothing is left to test, it plans to the goal with
what it learned.

Test order (its only prior knowledge): things that can be used up come last, so that a level's
only key is not spent before the door was tried without it. Order: empty-handed walks and pushes;
pushing a crate off a button (only where it can be pushed back); walking into yellow; pushing into
yellow; walks while carrying something (into another yellow first); pushes into crates while
carrying; pushes into cyan; pushes of purple crates into anything else. A test that may make a
key crate prefers a crate that can still be moved. It never pushes a crate onto the goal, and
walks into the goal only to finish.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from escagent import vocab
from escagent.env import make
from escagent.levels import Level
from escagent.memory import Memory, StatusChange
from escagent.memory.knowledge import Knowledge
from escagent.memory.percept import snapshot
from escagent.planning.paths import plan_path
from escagent.types import EpisodeRecord, TurnRecord

from .base import TurnObserver
from .explorer_world import (
    CODE,
    GOAL_COLOUR,
    VANISHED,
    Belief,
    Found,
    Geometry,
    Key,
    Model,
    Move,
    colour,
    search,
)

KEY_COLOUR = vocab.BY_KIND["key"].colour
KEY_DOOR_COLOUR = vocab.BY_KIND["key_door"].colour
KEY_CRATE_COLOUR = vocab.BY_KIND["key_crate"].colour
BUTTON_COLOUR = vocab.BY_KIND["button"].colour


class ExplorerAgent:
    """Systematic tests, verified by the memory, then a plan to the goal.

    Args:
        max_steps: step budget (default: the level's).
        memory_db: memory database to read and write (default: a private in-memory one, so
            every episode starts knowing nothing).
        memory: the named memory (namespace) in that database.
        start_from: ``NAME`` or ``NAME@VERSION``: when ``memory`` is still empty, start it from
            that memory's world model (now, or as it was at that version).
        run_id: provenance id of this run (default: random).
        episode: episode index recorded as provenance.
        max_expansions: search budget per plan (believed states expanded).
    """

    name = "explorer"

    def __init__(
        self,
        max_steps: int | None = None,
        memory_db: str | Path | None = None,
        memory: str = "default",
        start_from: str | None = None,
        run_id: str | None = None,
        episode: int = 0,
        max_expansions: int = 3000,
    ) -> None:
        self.max_steps = max_steps
        self.memory_db = memory_db
        self.memory = memory
        self.start_from = start_from
        self.run_id = run_id
        self.episode = episode
        self.max_expansions = max_expansions

    def run(
        self,
        level: str | Path | Level,
        seed: int | None = None,
        observer: TurnObserver | None = None,
    ) -> EpisodeRecord:
        started = time.perf_counter()
        env = make(level, max_steps=self.max_steps)
        env.reset(seed=seed)
        mem = self._memory()
        mem.start_episode(env.level, self.episode)
        run = _Run(self, env, mem, observer)
        error = run.play()
        s = mem.score(env.level)
        extra: dict[str, Any] = {
            "discoveries": run.discovered,
            "retracted": run.retracted,
            "world_model_precision": s.precision,
            "world_model_recall": s.recall,
            "gold_missing": s.missing,
            "gold_verified_at": [h.model_dump() for h in s.verified_at],
            "tests": [_key_text(k) for k in run.tested],
            "world_model": mem.world_model_text(),
            "world_model_rules": [r.text for r in mem.world_model_rules()],
            "memory": mem.name,
            "memory_db": str(mem.store.path),
        }
        return EpisodeRecord(
            level=env.level.name,
            agent=self.name,
            seed=seed,
            completed=run.completed,
            steps=len(run.actions),
            actions=run.actions,
            plan=" | ".join(run.log),
            seconds=time.perf_counter() - started,
            turns=run.turns,
            budgets={"max_steps": env.max_steps},
            config={"memory_db": str(mem.store.path), "memory": mem.name, "run_id": mem.run_id},
            error=error,
            extra=extra,
        )

    def _memory(self) -> Memory:
        db = self.memory_db if self.memory_db is not None else ":memory:"
        mem = Memory.open(db, self.memory, run_id=self.run_id)
        if self.start_from and not mem.rules():
            source, _, version = self.start_from.partition("@")
            if source not in mem.store.memories():
                raise ValueError(
                    f"start_from: memory {source!r} is not in {mem.store.path}; memories there: "
                    + ", ".join(mem.store.memories())
                )
            mem = Memory.fork(
                mem.store, source, self.memory, int(version) if version else None,
                run_id=mem.run_id,
            )  # fmt: skip
        return mem


def _key_text(key: Key) -> str:
    return " ".join("floor" if part is None else str(part) for part in key)


class _Run:
    """One episode of the explorer."""

    def __init__(self, agent: ExplorerAgent, env: Any, mem: Memory, observer: TurnObserver | None):
        self.agent = agent
        self.env = env
        self.mem = mem
        self.observer = observer
        self.geo = Geometry.of(env.width, env.height)
        self.actions: list[int] = []
        self.discovered: list[str] = []
        self.retracted: list[str] = []
        self.tested: list[Key] = []
        self.tried: set[Key] = set()
        self.turns: list[TurnRecord] = []
        self.log: list[str] = []
        self.completed = False
        self.truncated = False

    # ------------------------------------------------------------------ the loop
    def play(self) -> str | None:
        while not (self.completed or self.truncated):
            belief = Belief.of(snapshot(self.env))
            model = Model(self.geo, Knowledge.of(self.mem.verified()))
            found = self._next_test(model, belief)
            if found is None:
                found = search(
                    model,
                    belief,
                    lambda key, b, m: None,  # no tests: the goal
                    goal=True,
                    heuristic=_goal_distance(model, belief),
                    max_expansions=self.agent.max_expansions * 4,
                )
                if found is None:
                    return "no test left and no plan to the goal with what was verified"
            self._execute(model, found)
        if self.truncated and not self.completed:
            return "step budget used up"
        return None

    def _next_test(self, model: Model, belief: Belief) -> Found | None:
        """The nearest test of the best class that can be reached; situations a search finds
        out of reach are dropped for this episode."""
        wanted = {
            k: r for k in _possible_keys(model, belief) if (r := self._rank(model, k)) is not None
        }
        prune = _dead_crates(model, belief)
        for cls in sorted(set(wanted.values())):
            keys = {k for k, r in wanted.items() if r == cls}

            def rank(
                key: Key, b: Belief, m: Move, keys: set[Key] = keys, cls: int = cls
            ) -> tuple[int, int] | None:
                if key not in keys:
                    return None
                if key[0] == "release" and not _reversible(model, b, m):
                    return None
                if cls in _MAKES_KEY_CRATE:
                    return cls, _STUCK_COST * (2 - min(2, _mobility(model, b, m.cell)))
                return cls, 0

            found = search(
                model,
                belief,
                rank,
                prune=prune,
                heuristic=_test_heuristic(model, belief, keys),
                max_expansions=self.agent.max_expansions,
            )
            if found is not None:
                return found
            self.tried |= keys
        return None

    def _rank(self, model: Model, key: Key) -> int | None:
        """The class of a test situation (lower first; None: never tested)."""
        if key in self.tried:
            return None
        kind = key[0]
        if kind == "walk":
            target, carrying = key[1], key[2]
            if target == GOAL_COLOUR:
                return None
            if carrying is not None:
                seconds = model.k.walk(str(target), None) == "picked_up"
                return CARRY_INTO_PICKUP if seconds else CARRY_WALK
            return PICKUP if target == KEY_COLOUR else PLAIN
        if kind == "push":
            mover, target, carrying = key[1], key[2], key[3]
            if target == GOAL_COLOUR:
                return None
            if carrying is not None:
                return TRANSFER if target in model.k.pushable or target in _CRATES else None
            if target == KEY_COLOUR:
                return ABSORB
            if target == KEY_DOOR_COLOUR:
                return KEY_DOOR_PUSH
            return KEY_CRATE_PUSH if mover == KEY_CRATE_COLOUR else PLAIN
        if kind == "press":
            return PLAIN
        if kind == "release":
            return RELEASE
        return None

    # ------------------------------------------------------------------ acting
    def _execute(self, model: Model, found: Found) -> None:
        what = _key_text(found.key) if found.key else "goal"
        self.log.append(f"{'goal' if found.goal else 'test ' + what} ({len(found.moves)} moves)")
        turn = TurnRecord(index=len(self.turns), reasoning=self.log[-1])
        if found.key is not None and not found.goal:
            self.tried.add(found.key)
            self.tested.append(found.key)
        for i, move in enumerate(found.moves):
            belief = Belief.of(snapshot(self.env))
            passable = _passable(model, belief)
            x, y = self.env.agent_pos
            leg = plan_path(
                (int(x), int(y), int(self.env.agent_dir)),
                [self.geo.xy(move.cell)],
                passable,
                self.geo.width,
                self.geo.height,
                face=move.d,
                enter_last=False,
            )
            if not leg.ok or leg.actions is None:
                turn.invalid.append(f"no path to {self.geo.xy(move.approach)}: {leg.reason}")
                break
            for action in [*leg.actions, 2]:
                self._step(action, turn)
                if self.completed or self.truncated:
                    break
            if self.completed or self.truncated:
                break
            expected = found.predicted[i]
            if expected is None or Belief.of(snapshot(self.env)).key() != expected.key():
                break  # a test, or a surprise: replan from what is seen now
        self.turns.append(turn)
        if self.observer is not None:
            self.observer(turn)

    def _step(self, action: int, turn: TurnRecord) -> None:
        _, _, terminated, truncated, info = self.mem.step(
            self.env, action, step=self.env.step_count + 1
        )
        self.actions.append(action)
        turn.actions.append(action)
        turn.events.extend(e.to_dict() for e in info["events"])
        changes: list[StatusChange] = info["memory_changes"]
        for c in changes:
            if c.new == "verified":
                self.discovered.append(c.rule)
                turn.report += f"verified {c.rule}. "
            elif c.new in ("refuted", "retracted"):
                turn.report += f"{c.new} {c.rule}. "
                if c.new == "retracted":
                    self.retracted.append(c.rule)
        self.completed = bool(terminated)
        self.truncated = bool(truncated)


_CRATES = {vocab.BY_KIND["crate"].colour, vocab.BY_KIND["key_crate"].colour}
#: Test classes, in the order they are tried (see the module docstring).
PLAIN, RELEASE, PICKUP, ABSORB, CARRY_INTO_PICKUP, CARRY_WALK, TRANSFER = range(7)
KEY_DOOR_PUSH, KEY_CRATE_PUSH = 7, 8
#: Classes whose test may turn the pushed crate into a key crate, and the extra cost per blocked
#: way of moving that crate afterwards (a key crate that cannot move opens nothing).
_MAKES_KEY_CRATE = frozenset({ABSORB, TRANSFER})
_STUCK_COST = 30


def _mobility(model: Model, b: Belief, cell: int) -> int:
    """In how many directions the crate at ``cell`` could be pushed onto walkable floor."""
    steps, walkable = model.geo.step, model.walkable
    count = 0
    for d in range(4):
        ahead, behind = steps[d][cell], steps[(d + 2) % 4][cell]
        if ahead >= 0 and behind >= 0 and walkable[b.cells[ahead]] and walkable[b.cells[behind]]:
            count += 1
    return count


def _possible_keys(model: Model, b: Belief) -> set[Key]:
    """Untested situations the believed world could offer: walks into the colours present and
    pushes of the pushable ones into each (also carrying what can be picked up), and the button
    situations. Colours known rules can create (``becomes``) count as present."""
    k = model.k
    present: set[str] = {c for c in map(colour, set(b.cells)) if c is not None}
    vanished = any(c >= VANISHED for c in b.cells)
    for rule in k.rules:
        present |= {c for c in (rule.becomes, rule.target_becomes) if c}
    carried = {c for (c, s), what in k.walks.items() if what == "picked_up"} & present
    if b.carrying is not None:
        carried.add(b.carrying)
    states: list[str | None] = [None, *sorted(carried)]
    keys: set[Key] = set()
    for c in present:
        for s in states:
            if k.walk(c, s) is None:
                keys.add(("walk", c, s))
    for x in present & k.pushable:
        for t in [None, *present]:
            for s in states:
                if k.push(x, t, s) is None:
                    keys.add(("push", x, t, s))
        if BUTTON_COLOUR in present | ({colour(c) for c in set(b.under)} - {None}):
            if not k.doors_on_press(x, BUTTON_COLOUR, True):
                keys.add(("press", x, BUTTON_COLOUR))
            known_press = k.doors_on_press(x, BUTTON_COLOUR, True)
            if (vanished or known_press) and not k.doors_on_release(x, BUTTON_COLOUR):
                keys.add(("release", x, BUTTON_COLOUR))
    return keys


def _passable(model: Model, belief: Belief) -> Any:
    width, cells, walkable = model.geo.width, belief.cells, model.walkable

    def ok(x: int, y: int) -> bool:
        return walkable[cells[y * width + x]]

    return ok


def _reversible(model: Model, b: Belief, m: Move) -> bool:
    """Pushing a crate off a button at ``m``: can it be pushed straight back afterwards?"""
    dest = model.geo.step[m.d][m.cell]
    back = model.geo.step[m.d][dest] if dest >= 0 else -1
    if dest < 0 or back < 0 or not model.walkable[b.cells[back]]:
        return False
    cells = bytearray(b.cells)
    cells[m.cell], cells[dest] = b.under[m.cell], b.cells[m.cell]
    after = Belief(bytes(cells), b.under, m.cell, b.carrying)
    return bool(model.region(after) >> (8 * back) & 1)


def _static_obstacle(model: Model, code: int) -> bool:
    """A cell that stops agents and crates for good, as far as the memory knows: a colour that
    blocks an empty-handed agent, is not pushed, no carried object is known to open, and that no
    known button rule makes vanish."""
    c = colour(code)
    k = model.k
    if c is None or c in k.pushable or k.walk(c, None) != "blocked":
        return False
    if any(what == "opened" for (col, _), what in k.walks.items() if col == c):
        return False
    return not any(c in doors for doors in (*k.press.values(), *k.press_last.values()))


def _distance_to(model: Model, start: Belief, cells: set[int]) -> list[int]:
    """Moves from every cell to the nearest of ``cells`` over cells that are not static
    obstacles (a relaxed distance, for heuristics)."""
    n = len(start.cells)
    far = 4 * n
    dist = [far] * n
    for c in cells:
        dist[c] = 0
    todo = list(cells)
    steps = model.geo.step
    blocked = [_static_obstacle(model, start.cells[i]) for i in range(n)]
    while todo:
        nxt: list[int] = []
        for cur in todo:
            for table in steps:
                c = table[cur]
                if c >= 0 and dist[c] == far and not blocked[c]:
                    dist[c] = dist[cur] + 1
                    nxt.append(c)
        todo = nxt
    return dist


def _test_heuristic(model: Model, start: Belief, keys: set[Key]) -> Any:
    """Distance from the agent to the nearest cell the wanted tests are about (the walked-into
    colour, the push target, the button), minus one, doubled (weighted A*: a near-cheapest test
    found fast)."""
    wanted: set[str] = set()
    for key in keys:
        if key[0] == "walk":
            wanted.add(str(key[1]))
        elif (key[0] == "push" and key[2] is not None) or key[0] in ("press", "release"):
            wanted.add(str(key[2]))
    codes = {CODE[c] for c in wanted}
    cells = {
        i for i in range(len(start.cells)) if start.cells[i] in codes or start.under[i] in codes
    }
    if not cells:
        return None
    dist = _distance_to(model, start, cells)

    def h(b: Belief) -> int:
        return 2 * max(0, dist[b.agent] - 1)

    return h


def _dead_crates(model: Model, start: Belief) -> Any:
    """A pruning test: True when fewer crates stand where they could still reach a button than
    there are buttons (reverse pushes from every button over non-obstacle cells)."""
    pink = CODE[BUTTON_COLOUR]
    buttons = [i for i in range(len(start.cells)) if pink in (start.cells[i], start.under[i])]
    if not buttons or not model.k.pushable:
        return None
    steps = model.geo.step
    blocked = [_static_obstacle(model, start.cells[i]) for i in range(len(start.cells))]
    live = set(buttons)
    todo = list(buttons)
    while todo:
        t = todo.pop()
        for d in range(4):
            back = (d + 2) % 4
            c = steps[back][t]  # the crate came from c, pushed in direction d
            a = steps[back][c] if c >= 0 else -1  # by an agent standing at a
            if c < 0 or a < 0 or c in live or blocked[c] or blocked[a]:
                continue
            live.add(c)
            todo.append(c)
    live_mask = sum(1 << (8 * i) for i in live)
    need = len(buttons)

    def prune(b: Belief) -> bool:
        alive = model.mask(b.cells, model.crate_table) & live_mask
        return alive.bit_count() < need

    return prune


def _goal_distance(model: Model, start: Belief) -> Any:
    """Relaxed distance to the goal colour (only static obstacles block), doubled: a weighted
    A* heuristic for the final plan."""
    goal = CODE[GOAL_COLOUR]
    cells = {i for i in range(len(start.cells)) if goal in (start.cells[i], start.under[i])}
    dist = _distance_to(model, start, cells)

    def h(b: Belief) -> int:
        return 2 * dist[b.agent]

    return h
