"""The search simulator reproduces EscGridEnv exactly: whole state compared after every step."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from escagent.env import EscGridEnv, make
from escagent.levels import builtin_names

from escagent.planning.simulator import World, encode_env, from_env, run, step

from .planning_levels import level_from_rows, random_level


def _compare_walk(env: EscGridEnv, actions: list[int]) -> int:
    """Step env and simulator side by side; assert the full state agrees; return steps run."""
    world, state = from_env(env)
    for i, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        state = step(world, state, action)
        assert state == encode_env(world, env), f"{env.level.name}: differs after step {i}"
        assert world.is_goal(state) == terminated
        if terminated or truncated:
            break
    assert world.grid_text(state) == env.grid_text()
    assert tuple(world.agent(state)) == (*env.agent_pos, env.agent_dir)
    return i + 1


@pytest.mark.parametrize("name", builtin_names())
def test_random_walks_on_every_builtin_level(name: str) -> None:
    for seed in (0, 1):
        env = make(name)
        env.reset(seed=seed)
        rng = random.Random(f"{name}:{seed}")
        _compare_walk(env, rng.choices((0, 1, 2), weights=(1, 1, 3), k=250))


def test_random_walks_on_dense_random_levels() -> None:
    """Dense little levels meet every rule many times (checked: the events below all occur)."""
    kinds: set[str] = set()
    for k in range(160):
        rng = random.Random(k)
        env = EscGridEnv(random_level(rng))
        env.reset(seed=0)
        world, state = from_env(env)
        for action in rng.choices((0, 1, 2), weights=(1, 1, 3), k=120):
            _, _, terminated, _, info = env.step(action)
            kinds.update(e.kind for e in info["events"])
            state = step(world, state, action)
            assert state == encode_env(world, env), f"level {k}:\n{env.ascii()}"
            if terminated:
                assert world.is_goal(state)
                break
    wanted = {
        "crate_pushed",
        "button_pressed",
        "button_released",
        "doors_opened",
        "doors_closed",
        "key_picked_up",
        "key_door_opened",
        "key_crate_made",
        "key_crate_duplicated",
        "carried_key_used_up",
        "goal_reached",
    }
    assert wanted <= kinds, f"never exercised: {sorted(wanted - kinds)}"


def test_a_door_hidden_under_a_crate_keeps_its_state() -> None:
    """Press the button, push a crate onto the open door, release the button (the visible door
    closes), push the crate off: the hidden door comes back open, as in the environment."""
    level = level_from_rows(
        [
            "wwwwwwww",
            "w......w",
            "w.cpc..w",
            "w...D..w",
            "w...d..w",
            "w.....gw",
            "wwwwwwww",
        ],
        direction="down",
    )
    env = EscGridEnv(level)
    env.reset(seed=0)
    press = [2, 0, 2]
    crate_onto_door = [0, 2, 1, 2, 2, 1, 2]
    release = [1, 1, 2, 0, 2, 2, 0, 2, 0, 2]
    push_off = [1, 2, 0, 2]
    _compare_walk(env, press + crate_onto_door + release + push_off)
    rows = env.grid_text().split("\n")
    assert env.agent_pos == (4, 3)
    assert (rows[3][4], rows[4][4], rows[3][5]) == ("D", "d", "c")


def test_matches_the_thesis_reference_traces(reference: Path) -> None:
    lines = (reference / "differential_traces.jsonl").read_text().splitlines()
    for line in lines:
        trace = json.loads(line)
        env = EscGridEnv(trace["level"], random_goal=False)
        env.reset(seed=0)
        world, state = from_env(env)
        actions = [int(a) for a in trace["actions"]]
        states = run(world, state, actions)
        poses = [list(world.agent(s)) for s in states]
        assert poses == trace["agent"][: len(poses)], trace["level"]
        assert "".join(str(s[1]) for s in states) == trace["carrying"][: len(states)]
        ended = len(states) - 1 if world.is_goal(states[-1]) else None
        assert ended == trace["terminated_at"], trace["level"]
        changes = {(x, y): letter for _, x, y, letter in trace["grid_changes"]}
        final = world.grid_text(states[-1]).split("\n")
        for (x, y), letter in changes.items():  # the last change of every cell stands at the end
            last = [c for c in trace["grid_changes"] if (c[1], c[2]) == (x, y)][-1][3]
            assert final[y][x] == last, (trace["level"], x, y, letter)


def test_world_views_round_trip() -> None:
    env = make("lvl_13b")
    env.reset(seed=0)
    world = World.from_env(env)
    state = encode_env(world, env)
    assert world.grid_text(state) == env.grid_text()
    assert world.ascii(state) == env.ascii()
    assert (
        world.initial_state(
            (5, 8, 0),
            crates=[
                (x, y) for y, r in enumerate(env.level.grid) for x, ch in enumerate(r) if ch == "c"
            ],
        )
        == state
    )
