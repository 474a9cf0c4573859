"""EscGridEnv: the thesis' gridworld of unfamiliar objects as a MiniGrid environment.

The dynamics of "move forward" follow the thesis' own implementation cell for cell (checked against
its recorded differential traces); they are written out in :meth:`EscGridEnv._forward`. Every step
returns typed :mod:`escagent.types` events in ``info["events"]``.

Speed: the observation array is kept up to date cell by cell as objects change instead of
re-encoding the whole grid each step, so a step costs a few look-ups and one small array copy.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, SupportsFloat

import numpy as np
from escagent.levels import Level, load_level
from gymnasium import spaces
from minigrid.core.constants import TILE_PIXELS
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Goal, Key, Wall, WorldObj
from minigrid.minigrid_env import MiniGridEnv
from minigrid.utils.rendering import (
    downsample,
    fill_coords,
    point_in_rect,
    point_in_triangle,
    rotate_fn,
)

from escagent import types as ev
from escagent import vocab

from .minigrid_tables import COLOR_TO_IDX, COLORS, OBJECT_TO_IDX
from .objects import Button, ButtonDoor, Crate, FalseWall, KeyDoor, PlainKey, kind_of, letter_of
from .objects import object_for_letter as _object_for_letter
from .wrappers import refuse_stock_wrapper

MISSION = "reach the green goal"
_EMPTY_CODE = (OBJECT_TO_IDX["empty"], 0, 0)
_AGENT_IDX = OBJECT_TO_IDX["agent"]


StepResult = tuple[dict[str, Any], SupportsFloat, bool, bool, dict[str, Any]]


def _mission() -> str:
    return MISSION


def _passable(obj: WorldObj | None) -> bool:
    """Cells the agent walks into and a crate slides onto (empty, false wall, button, open door,
    goal)."""
    return (
        obj is None
        or isinstance(obj, FalseWall | Button | Goal)
        or (isinstance(obj, ButtonDoor) and obj.is_open)
    )


class EscGridEnv(MiniGridEnv):
    """A gymnasium/MiniGrid environment for one EscGridEnv level.

    Args:
        level: a built-in level name (``"lvl_5"``), a path to a ``.level`` file, or a
            :class:`~escagent.levels.Level`.
        max_steps: episode length before truncation (default: the level's, 1000 for the thesis').
        random_goal: place the goal of ``*_rand`` levels at reset (column 19, a row drawn from the
            reset seed). ``False`` reproduces the thesis' recordings, which had no goal placed.
        render_mode: ``"rgb_array"``, ``"human"`` or ``"ansi"`` (Gymnasium's text mode: the letter
            grid with the agent as ``> v < ^``, one string per ``render()``).
    """

    metadata = {"render_modes": ["human", "rgb_array", "ansi"], "render_fps": 10}  # noqa: RUF012
    agent_pos: tuple[int, int]
    carrying: WorldObj | None  # type: ignore[assignment]  # MiniGrid declares it as None

    def __init__(
        self,
        level: str | Path | Level = "lvl_1",
        *,
        max_steps: int | None = None,
        random_goal: bool = True,
        render_mode: str | None = None,
        tile_size: int = TILE_PIXELS,
        screen_size: int | None = 640,
    ) -> None:
        self.level: Level = level if isinstance(level, Level) else load_level(level)
        self.random_goal = random_goal
        super().__init__(
            mission_space=MissionSpace(mission_func=_mission),
            width=self.level.width,
            height=self.level.height,
            max_steps=max_steps if max_steps is not None else self.level.max_steps,
            see_through_walls=True,
            render_mode=render_mode,
            tile_size=tile_size,
            screen_size=screen_size,
            highlight=False,
        )
        # Three primitives only (the thesis restricted MiniGrid's seven): left, right, forward.
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, (self.width, self.height, 3), dtype=np.uint8),
                "direction": spaces.Discrete(4),
                "mission": MissionSpace(mission_func=_mission),
            }
        )
        self._enc = np.zeros((self.width, self.height, 3), dtype=np.uint8)
        self._buttons: list[Button] = []
        self._doors: list[tuple[tuple[int, int], ButtonDoor]] = []
        self.goal_pos: tuple[int, int] | None = None

    @property  # type: ignore[override]  # gymnasium declares a plain attribute
    def observation_space(self) -> spaces.Dict:
        """The full-grid observation space. Read by one of the stock MiniGrid wrappers that
        cannot work here (:data:`escagent.env.wrappers.WHY`), it raises
        :class:`~escagent.env.wrappers.IncompatibleWrapper` naming escagent's variant."""
        refuse_stock_wrapper()
        return self._observation_space

    @observation_space.setter
    def observation_space(self, space: spaces.Dict) -> None:
        self._observation_space = space

    # ------------------------------------------------------------------ state
    def _put(self, x: int, y: int, obj: WorldObj | None) -> None:
        """Set a cell and keep the observation encoding in step with it."""
        self.grid.set(x, y, obj)
        self._enc[x, y] = obj.encode() if obj is not None else _EMPTY_CODE

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        self._enc[:] = _EMPTY_CODE
        self._buttons = []
        self._doors = []
        self.goal_pos = None
        for y, row in enumerate(self.level.grid):
            for x, letter in enumerate(row):
                obj = _object_for_letter(letter)
                if obj is None:
                    continue
                self._put(x, y, obj)
                if isinstance(obj, Button):
                    self._buttons.append(obj)
                elif isinstance(obj, ButtonDoor):
                    self._doors.append(((x, y), obj))
                elif isinstance(obj, Goal):
                    self.goal_pos = (x, y)
        rg = self.level.random_goal
        if rg is not None and self.random_goal:
            gy = int(self.np_random.integers(rg.y_min, rg.y_max + 1))
            self._put(rg.x, gy, Goal())
            self.goal_pos = (rg.x, gy)
        self.agent_pos = self.level.start
        self.agent_dir = self.level.direction

    def gen_obs(self) -> dict[str, Any]:
        image = self._enc.copy()
        x, y = self.agent_pos
        colour = vocab.AGENT_CARRYING_COLOUR if self.carrying is not None else vocab.AGENT_COLOUR
        image[x, y] = (_AGENT_IDX, COLOR_TO_IDX[colour], self.agent_dir)
        return {"image": image, "direction": self.agent_dir, "mission": self.mission}

    def reset(  # type: ignore[override]  # MiniGrid annotates with an unbound TypeVar
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        refuse_stock_wrapper()  # a stock wrapper that cannot work here, behind other wrappers
        obs, info = super().reset(seed=seed, options=options)
        info["events"] = []
        return obs, info

    # ------------------------------------------------------------------ dynamics
    def step(self, action: Any) -> StepResult:  # type: ignore[override]  # unbound TypeVar upstream
        a = int(action)
        if a not in (0, 1, 2):
            raise ValueError(
                f"invalid action {action!r}: EscGridEnv takes 0 (turn left), 1 (turn right) or "
                "2 (move forward)"
            )
        self.step_count += 1
        events: list[ev.Event] = []
        terminated = False
        if a == 2:
            terminated = self._forward(events)
        else:
            old = self.agent_dir
            self.agent_dir = (old + (1 if a == 1 else -1)) % 4
            events.append(ev.Turned(old, self.agent_dir))
        reward = self._reward() if terminated else 0.0
        truncated = self.step_count >= self.max_steps
        if self.render_mode == "human":
            self.render()
        return self.gen_obs(), reward, terminated, truncated, {"events": events}

    def _reward(self) -> float:
        """``1 - 0.99 * step_count / max_steps`` on reaching the goal (the thesis' reward)."""
        return 1 - 0.99 * (self.step_count / self.max_steps)

    def _in_grid(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def _forward(self, events: list[ev.Event]) -> bool:
        """Apply "move forward" and return whether the goal was reached."""
        ax, ay = self.agent_pos
        dx, dy = vocab.DIRECTION_VECTORS[self.agent_dir]
        fx, fy = ax + dx, ay + dy
        if not self._in_grid(fx, fy):  # 1. the edge of the world
            events.append(ev.Blocked((ax, ay), (fx, fy), None, "edge"))
            return False
        front = self.grid.get(fx, fy)
        if _passable(front):  # 2. walk in (standing on a button does not press it)
            return self._move_agent((fx, fy), front, events)
        if isinstance(front, Key):  # 4. pick the key up
            if self.carrying is not None:
                return self._blocked(front, (fx, fy), events)
            self.carrying = front
            self._put(fx, fy, None)
            events.append(ev.KeyPickedUp((fx, fy)))
            return self._move_agent((fx, fy), None, events)
        if isinstance(front, KeyDoor):  # 5. unlock with the carried key
            if self.carrying is None:
                return self._blocked(front, (fx, fy), events)
            self.carrying = None
            self._put(fx, fy, None)
            events.append(ev.KeyDoorOpened((fx, fy), "agent"))
            return self._move_agent((fx, fy), None, events)
        if isinstance(front, Crate):  # 6. push
            return self._push(front, (fx, fy), (fx + dx, fy + dy), events)
        return self._blocked(front, (fx, fy), events)  # 3. wall, closed door

    def _blocked(
        self,
        obj: WorldObj | None,
        at: tuple[int, int],
        events: list[ev.Event],
        beyond: WorldObj | None = None,
        beyond_edge: bool = False,
    ) -> bool:
        beyond_colour = beyond.color if beyond is not None else None
        beyond_kind = "edge" if beyond_edge else kind_of(beyond)
        events.append(
            ev.Blocked(
                self.agent_pos,
                at,
                obj.color if obj else None,
                kind_of(obj) or "empty",
                beyond_colour,
                beyond_kind,
            )
        )
        return False

    def _move_agent(
        self, to: tuple[int, int], entered: WorldObj | None, events: list[ev.Event]
    ) -> bool:
        events.append(
            ev.Moved(self.agent_pos, to, entered.color if entered else None, kind_of(entered))
        )
        self.agent_pos = to
        if isinstance(entered, Goal):
            events.append(ev.GoalReached(to))
            return True
        return False

    def _push(
        self, crate: Crate, at: tuple[int, int], beyond: tuple[int, int], events: list[ev.Event]
    ) -> bool:
        bx, by = beyond
        if not self._in_grid(bx, by):  # 6a
            return self._blocked(crate, at, events, beyond_edge=True)
        target = self.grid.get(bx, by)
        if _passable(target):  # 6b: the crate slides, the agent follows
            uncovered = crate.under
            crate.under = target
            self._put(at[0], at[1], uncovered)
            self._put(bx, by, crate)
            events.append(
                ev.CratePushed(
                    at,
                    beyond,
                    crate.color,
                    target.color if target else None,
                    kind_of(target),
                    uncovered.color if uncovered else None,
                    kind_of(uncovered),
                )
            )
            changed = False
            if isinstance(uncovered, Button):
                uncovered.active = False
                self._enc[at] = uncovered.encode()
                events.append(ev.ButtonReleased(at))
                changed = True
            if isinstance(target, Button):
                target.active = True
                events.append(ev.ButtonPressed(beyond))
                changed = True
            if changed:
                self._update_doors(events)
            return self._move_agent(at, uncovered, events)
        if isinstance(target, Key) and not crate.is_key_crate:  # 6c: absorb the key
            self._put(bx, by, None)
            crate.set_key_crate(True)
            self._enc[at] = crate.encode()
            events.append(ev.KeyCrateMade(at, "key_absorbed", beyond))
            return False
        if isinstance(target, KeyDoor) and crate.is_key_crate:  # 6d: unlock with the key crate
            self._put(bx, by, None)
            crate.set_key_crate(False)
            self._enc[at] = crate.encode()
            events.append(ev.KeyDoorOpened(beyond, "key_crate", at))
            return False
        if isinstance(target, Crate):  # 6e
            if crate.is_key_crate and not target.is_key_crate:
                target.set_key_crate(True)
                self._enc[bx, by] = target.encode()
                events.append(ev.KeyCrateDuplicated(at, beyond))
                return False
            if self.carrying is not None:
                self.carrying = None
                made = not crate.is_key_crate
                crate.set_key_crate(True)
                self._enc[at] = crate.encode()
                events.append(
                    ev.KeyCrateMade(at, "carried_key") if made else ev.CarriedKeyUsedUp(at)
                )
                return False
        return self._blocked(crate, at, events, beyond=target)  # 6f

    def _update_doors(self, events: list[ev.Event]) -> None:
        """Open every button door in the grid when all buttons are active, else close them.
        A door hidden under a crate is not in the grid and keeps its state (the reference's
        behaviour)."""
        want_open = all(b.active for b in self._buttons)
        opened: list[tuple[int, int]] = []
        closed: list[tuple[int, int]] = []
        for pos, door in self._doors:
            if self.grid.get(*pos) is not door or door.is_open == want_open:
                continue
            door.is_open = want_open
            self._enc[pos] = door.encode()
            (opened if want_open else closed).append(pos)
        if opened:
            events.append(ev.DoorsOpened(tuple(opened)))
        if closed:
            events.append(ev.DoorsClosed(tuple(closed)))

    # ------------------------------------------------------------------ views
    def grid_text(self) -> str:
        """The grid as one letter per cell, rows joined by newlines (the agent is not drawn)."""
        g = self.grid
        return "\n".join(
            "".join(letter_of(g.get(x, y)) for x in range(self.width)) for y in range(self.height)
        )

    def ascii(self) -> str:
        """:meth:`grid_text` with the agent drawn as an arrow (``>v<^``), for terminals."""
        rows = [list(r) for r in self.grid_text().split("\n")]
        x, y = self.agent_pos
        rows[y][x] = ">v<^"[self.agent_dir]
        return "\n".join("".join(r) for r in rows)

    def render(self) -> Any:
        """``ansi``: :meth:`ascii` plus a newline; other modes as MiniGrid renders them."""
        if self.render_mode == "ansi":
            return self.ascii() + "\n"
        return super().render()

    def get_full_render(self, highlight: bool, tile_size: int) -> np.ndarray:
        """Render the whole grid; the agent is red, purple while it carries a key."""
        img = self.grid.render(tile_size, (-1, -1), None)
        x, y = self.agent_pos
        colour = vocab.AGENT_CARRYING_COLOUR if self.carrying is not None else vocab.AGENT_COLOUR
        tile = agent_tile(self.grid.get(x, y), self.agent_dir, colour, tile_size)
        img[y * tile_size : (y + 1) * tile_size, x * tile_size : (x + 1) * tile_size] = tile
        return img

    def save_png(self, path: str | Path, tile_size: int = 16) -> Path:
        """Render the current state and save it as a PNG."""
        from PIL import Image

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(self.get_full_render(False, tile_size)).save(path)
        return path


_AGENT_TILES: dict[tuple[Any, ...], np.ndarray] = {}


def agent_tile(under: WorldObj | None, direction: int, colour: str, tile_size: int) -> np.ndarray:
    """The agent's cell as :meth:`EscGridEnv.get_full_render` draws it (``under``: what it stands
    on), cached; the viewer builds its tile atlas from it."""
    key = (under.encode() if under is not None else None, direction, colour, tile_size)
    tile = _AGENT_TILES.get(key)
    if tile is None:
        subdivs = 3
        img = np.zeros((tile_size * subdivs, tile_size * subdivs, 3), dtype=np.uint8)
        fill_coords(img, point_in_rect(0, 0.031, 0, 1), (100, 100, 100))
        fill_coords(img, point_in_rect(0, 1, 0, 0.031), (100, 100, 100))
        if under is not None:
            under.render(img)
        tri = point_in_triangle((0.12, 0.19), (0.87, 0.50), (0.12, 0.81))
        tri = rotate_fn(tri, cx=0.5, cy=0.5, theta=0.5 * math.pi * direction)
        fill_coords(img, tri, COLORS[colour])
        tile = downsample(img, subdivs)
        _AGENT_TILES[key] = tile
    return tile


__all__ = [
    "MISSION",
    "Button",
    "ButtonDoor",
    "Crate",
    "EscGridEnv",
    "FalseWall",
    "KeyDoor",
    "PlainKey",
    "Wall",
]
