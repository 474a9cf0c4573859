"""EscGridEnv as a gymnasium/MiniGrid citizen: registration, checker, encoding, render, reset."""

from __future__ import annotations

import escagent.env as esc_env
import gymnasium
import numpy as np
import pytest
from escagent.env import EscGridEnv, decode_object, make
from escagent.levels import builtin_names, parse_level
from gymnasium.utils.env_checker import check_env
from minigrid.core.constants import IDX_TO_OBJECT

ALL_LEVELS = builtin_names()


def test_28_builtin_levels() -> None:
    assert len(ALL_LEVELS) == 28
    assert ALL_LEVELS[:3] == ["lvl_1", "lvl_1_rand", "lvl_2"]


@pytest.mark.parametrize("name", ALL_LEVELS)
def test_check_env_and_gymnasium_make(name: str) -> None:
    env = gymnasium.make(esc_env.env_id(name))
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs["image"].shape == (22, 22, 3) and obs["image"].dtype == np.uint8
    assert info["events"] == []
    env.close()


def test_observation_marks_agent_and_tracks_grid() -> None:
    env = make("lvl_5")
    obs, _ = env.reset(seed=0)
    assert IDX_TO_OBJECT[int(obs["image"][5, 8, 0])] == "agent"
    assert obs["direction"] == 0
    for _ in range(8):  # walk into the key at (13, 8)
        obs, *_ = env.step(2)
    assert env.carrying is not None and env.agent_pos == (13, 8)
    assert IDX_TO_OBJECT[int(obs["image"][13, 8, 0])] == "agent"
    # the key cell is empty floor in the grid now; the observation agrees with a fresh encode
    fresh = env.grid.encode()
    image = obs["image"].copy()
    image[13, 8] = fresh[13, 8]
    assert np.array_equal(image, fresh)


def test_encode_decode_round_trip_every_level() -> None:
    for name in ALL_LEVELS:
        env = make(name)
        env.reset(seed=0)
        encoded = env.grid.encode()
        for x in range(env.width):
            for y in range(env.height):
                obj = env.grid.get(x, y)
                back = decode_object(*encoded[x, y])
                if obj is None:
                    assert back is None
                else:
                    assert back is not None and back.encode() == obj.encode()
                    assert type(back).__name__ == type(obj).__name__


def test_stock_minigrid_env_still_works_after_import() -> None:
    stock = gymnasium.make("MiniGrid-DoorKey-5x5-v0", render_mode="rgb_array")
    obs, _ = stock.reset(seed=1)
    assert obs["image"].shape == (7, 7, 3)
    frame = stock.render()
    assert frame is not None and frame.shape[2] == 3
    grid = stock.unwrapped.grid
    decoded, _ = type(grid).decode(grid.encode())
    assert np.array_equal(decoded.encode(), grid.encode())
    from minigrid.core.constants import COLOR_NAMES

    assert sorted(["red", "green", "blue", "purple", "yellow", "grey"]) == COLOR_NAMES


def test_reward_termination_and_truncation() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    for _ in range(13):
        _, reward, terminated, _, _ = env.step(2)
        assert reward == 0 and not terminated
    _, reward, terminated, truncated, info = env.step(2)
    assert terminated and not truncated
    assert reward == pytest.approx(1 - 0.99 * 14 / 1000)
    assert [e.kind for e in info["events"]] == ["moved", "goal_reached"]

    short = make("lvl_1", max_steps=3)
    short.reset(seed=0)
    results = [short.step(0)[3] for _ in range(3)]
    assert results == [False, False, True]


def test_invalid_action_is_a_clear_error() -> None:
    env = make("lvl_1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0 \\(turn left\\), 1 \\(turn right\\) or 2"):
        env.step(5)


def test_edge_of_grid_blocks() -> None:
    level = parse_level("name: edge\nstart: 0, 0\ndirection: up\ngrid:\n...\n...\n..g\n")
    env = make(level)
    env.reset(seed=0)
    _, _, _, _, info = env.step(2)
    assert env.agent_pos == (0, 0)
    blocked = info["events"][0]
    assert blocked.kind == "blocked" and blocked.object == "edge" and blocked.at == (0, -1)


def test_reset_clears_buttons_doors_and_carrying() -> None:
    env = make("lvl_3")
    env.reset(seed=0)
    # push the crate at (9, 8) right onto the button at (12, 8): door (18, 9) opens
    kinds = [e.kind for _ in range(6) for e in env.step(2)[4]["events"]]
    assert "doors_opened" in kinds
    assert env.grid_text().split("\n")[9][18] == "D"
    env.reset(seed=0)
    assert env.grid_text().split("\n")[9][18] == "d"
    assert env.grid_text().split("\n")[8][9] == "c"
    assert all(not b.active for b in env._buttons)
    # the same pushes open the door again: nothing accumulated across resets
    kinds = [e.kind for _ in range(6) for e in env.step(2)[4]["events"]]
    assert kinds.count("doors_opened") == 1


def test_random_goal_follows_reset_seed() -> None:
    env = make("lvl_5_rand")
    rows = set()
    for seed in range(30):
        env.reset(seed=seed)
        assert env.goal_pos is not None and env.goal_pos[0] == 19
        rows.add(env.goal_pos[1])
        assert env.grid_text().split("\n")[env.goal_pos[1]][19] == "g"
    assert rows <= set(range(6, 16)) and len(rows) >= 5
    env.reset(seed=7)
    first = env.goal_pos
    env.reset(seed=7)
    assert env.goal_pos == first
    no_goal = make("lvl_5_rand", random_goal=False)
    no_goal.reset(seed=0)
    assert "g" not in no_goal.grid_text()


def test_determinism_same_seed_same_trajectory() -> None:
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, size=300).tolist()
    runs = []
    for _ in range(2):
        env = make("lvl_12")
        env.reset(seed=11)
        trace = []
        for a in actions:
            obs, reward, terminated, _truncated, info = env.step(a)
            trace.append(
                (obs["image"].tobytes(), reward, terminated, [e.to_dict() for e in info["events"]])
            )
        runs.append(trace)
    assert runs[0] == runs[1]


def test_rendering_rgb_array_and_png(tmp_path) -> None:
    env = EscGridEnv("lvl_12", render_mode="rgb_array", tile_size=8)
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.shape == (22 * 8, 22 * 8, 3)
    red = frame[8 * 8 + 4, 5 * 8 + 3]  # the agent's tile (5, 8) is drawn red
    assert red[0] > 200 and red[1] < 60
    path = env.save_png(tmp_path / "frame.png")
    from PIL import Image

    assert Image.open(path).size == (22 * 16, 22 * 16)


def test_agent_turns_purple_while_carrying() -> None:
    env = EscGridEnv("lvl_5", render_mode="rgb_array", tile_size=8)
    env.reset(seed=0)
    for _ in range(8):
        env.step(2)
    assert env.carrying is not None
    frame = env.render()
    x, y = env.agent_pos
    pixel = frame[y * 8 + 4, x * 8 + 3]
    assert tuple(pixel) != (255, 0, 0) and pixel[2] > 150  # purple (112, 39, 195)
