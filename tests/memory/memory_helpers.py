"""Crafted levels and a stepping helper for the memory tests."""

from __future__ import annotations

from escagent.env import EscGridEnv
from escagent.levels import Level, parse_level
from escagent.memory import Contact, Memory, contacts, snapshot

WIDTH = 12
F, L, R = 2, 0, 1
#: lvl_1 from the start (5, 8) facing right: turn around and walk left into the brown ring.
INTO_BROWN = [L, L, F, F, F]
#: lvl_3: walk right, push the crate from (9, 8) onto the button at (12, 8).
ONTO_BUTTON = [F] * 6
#: Two crates, two buttons: covering one of them opens nothing.
TWO_BUTTONS = """name: two_buttons
start: 1, 1
grid:
......d.....
..c.p.......
g...........
....p.......
"""


def corridor(row: str, *, top: str = "", name: str = "crafted") -> Level:
    """A 3-row level: the agent starts at (1, 1) facing right, ``row`` follows it on row 1
    (padded with floor); ``top`` is row 0 (e.g. a door); the goal sits at (0, 2)."""
    body = ("." + "." + row).ljust(WIDTH, ".")
    text = (
        f"name: {name}\nstart: 1, 1\ndirection: right\ngrid:\n"
        f"{top.ljust(WIDTH, '.')}\n{body}\n{'g'.ljust(WIDTH, '.')}\n"
    )
    return parse_level(text)


def play(level: Level, actions: list[int]) -> list[list[Contact]]:
    """The contacts of every step of ``actions`` on ``level``."""
    env = EscGridEnv(level)
    env.reset(seed=0)
    out = []
    for a in actions:
        before = snapshot(env)
        _, _, terminated, _, info = env.step(a)
        out.append(contacts(info["events"], before))
        if terminated:
            break
    return out


def run_memory(mem: Memory, level: Level, actions: list[int], episode: int = 0) -> None:
    """Play ``actions`` on ``level`` with every step observed by ``mem``."""
    env = EscGridEnv(level)
    env.reset(seed=0)
    mem.start_episode(level, episode)
    for a in actions:
        _, _, terminated, _, _ = mem.step(env, a)
        if terminated:
            break
