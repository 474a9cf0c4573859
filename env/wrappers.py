"""MiniGrid's observation wrappers that cannot work on EscGridEnv: a clear refusal, and variants.

MiniGrid's wrappers size and fill their observations from MiniGrid's global tables
(``OBJECT_TO_IDX``, ``COLOR_TO_IDX``), which EscGridEnv leaves untouched (importing escagent must
not change a stock environment's observations). EscGridEnv's objects (crates, buttons, key doors...)
have codes past the end of those tables, and its ``image`` observation is the whole grid, not the
agent's 7x7 view. Three stock wrappers therefore fail on it; the classes here have the same names,
arguments and observations, built from EscGridEnv's extended tables
(:mod:`escagent.env.minigrid_tables`):

* :class:`OneHotPartialObsWrapper`: one-hot of the ``image`` it is given (stock: ``IndexError``);
* :class:`RGBImgPartialObsWrapper`: the agent's-view picture, with a space of the picture's size
  (stock: a 56x56 picture in a space sized from the 22x22 grid);
* :class:`SymbolicObsWrapper`: ``(x, y, type)`` per cell (stock: ``KeyError`` on new types).

Every other wrapper in ``minigrid.wrappers`` works on EscGridEnv as it is (:data:`STOCK_WORKS`,
tested). :func:`alternative` names the variant of a stock wrapper.

The three stock ones refuse EscGridEnv when they are built (:class:`IncompatibleWrapper`, naming
the variant) instead of failing later with their own ``IndexError``/``KeyError``, or, worse,
returning a wrong encoding: EscGridEnv's ``observation_space`` and ``reset`` call
:func:`refuse_stock_wrapper`, which looks at who is asking (the stock wrapper's ``__init__``
sizing its observations, or its ``reset`` when other wrappers sit in between). A module-level
table cannot be redirected per environment without patching MiniGrid for everyone, so the
refusal is the environment's, and MiniGrid itself is left exactly as it is.
"""

from __future__ import annotations

import sys
from types import FrameType
from typing import Any

import numpy as np
from gymnasium import ObservationWrapper, spaces
from minigrid import wrappers as stock

from .minigrid_tables import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX

#: Stock wrappers that work on EscGridEnv unchanged (each tested on it).
STOCK_WORKS: tuple[str, ...] = (
    "ActionBonus",
    "DictObservationSpaceWrapper",
    "DirectionObsWrapper",
    "FlatObsWrapper",
    "FullyObsWrapper",
    "ImgObsWrapper",
    "MoveActionWrapper",
    "NoDeath",
    "PositionBonus",
    "RGBImgObsWrapper",
    "ReseedWrapper",
    "StochasticActionWrapper",
    "ViewSizeWrapper",
)


def _with_image(space: Any, image: spaces.Box) -> spaces.Dict:
    """``space`` (a Dict observation space) with its ``image`` entry replaced."""
    return spaces.Dict({**space.spaces, "image": image})


def _image_space(space: Any) -> Any:
    return space.spaces["image"]


class OneHotPartialObsWrapper(stock.OneHotPartialObsWrapper):
    """One-hot ``image``: per cell, one channel per object type, colour and state of EscGridEnv's
    tables (``len(OBJECT_TO_IDX) + len(COLOR_TO_IDX) + len(STATE_TO_IDX)`` channels)."""

    def __init__(self, env: Any, tile_size: int = 8) -> None:
        super().__init__(env, tile_size)
        width, height = env.observation_space["image"].shape[:2]
        self.channels = len(OBJECT_TO_IDX) + len(COLOR_TO_IDX) + len(STATE_TO_IDX)
        image = spaces.Box(0, 255, (width, height, self.channels), dtype=np.uint8)
        self.observation_space = _with_image(self.observation_space, image)

    def observation(self, obs: dict[str, Any]) -> dict[str, Any]:
        img = np.asarray(obs["image"], dtype=np.intp)
        out = np.zeros(_image_space(self.observation_space).shape, dtype=np.uint8)
        i, j = np.indices(img.shape[:2])
        out[i, j, img[..., 0]] = 1
        out[i, j, len(OBJECT_TO_IDX) + img[..., 1]] = 1
        out[i, j, len(OBJECT_TO_IDX) + len(COLOR_TO_IDX) + img[..., 2]] = 1
        return {**obs, "image": out}


class RGBImgPartialObsWrapper(stock.RGBImgPartialObsWrapper):
    """The agent's view (``agent_view_size`` cells square) as a picture of ``tile_size`` pixels a
    cell, in a space of that size."""

    def __init__(self, env: Any, tile_size: int = 8) -> None:
        super().__init__(env, tile_size)
        side = env.unwrapped.agent_view_size * tile_size
        image = spaces.Box(0, 255, (side, side, 3), dtype=np.uint8)
        self.observation_space = _with_image(self.observation_space, image)


class SymbolicObsWrapper(stock.SymbolicObsWrapper):
    """``image[x, y] = (x, y, type)`` with EscGridEnv's type codes (-1: empty)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        box = _image_space(self.observation_space)
        high = box.high.copy()
        high[:, :, 2] = max(OBJECT_TO_IDX.values())
        image = spaces.Box(low=box.low, high=high, dtype=box.dtype)
        self.observation_space = _with_image(self.observation_space, image)

    def observation(self, obs: dict[str, Any]) -> dict[str, Any]:
        env: Any = self.unwrapped
        types = np.full((env.width, env.height), -1, dtype=np.int64)
        for index, obj in enumerate(env.grid.grid):
            if obj is not None:
                types[index % env.width, index // env.width] = OBJECT_TO_IDX[obj.type]
        types[tuple(env.agent_pos)] = OBJECT_TO_IDX["agent"]
        xs, ys = np.mgrid[: env.width, : env.height]
        dtype = _image_space(self.observation_space).dtype
        return {**obs, "image": np.stack([xs, ys, types], axis=-1).astype(dtype)}


#: Stock wrapper name -> why it cannot work on EscGridEnv.
WHY: dict[str, str] = {
    "OneHotPartialObsWrapper": (
        "it sizes and fills its one-hot channels from MiniGrid's global tables (11 object types, "
        "6 colours, 3 states), which have no codes for EscGridEnv's crates, buttons, key doors, "
        "false walls and their colours"
    ),
    "RGBImgPartialObsWrapper": (
        "it sizes its picture from the observation, which on EscGridEnv is the whole grid, "
        "while it draws the agent's 7x7 view (every observation would be outside its space)"
    ),
    "SymbolicObsWrapper": (
        "it looks object types up in MiniGrid's global table, which has no crates, buttons, "
        "key doors or false walls"
    ),
}


class IncompatibleWrapper(TypeError):
    """A stock MiniGrid wrapper that cannot work on EscGridEnv was put around one."""


#: The refused stock wrappers.
_REFUSED: frozenset[type[Any]] = frozenset(getattr(stock, name) for name in WHY)
#: Code that reads the environment on behalf of a wrapper: each refused one's ``__init__`` (it
#: sizes its space from the environment's) and the ``reset`` every observation wrapper inherits.
_ASKING: frozenset[Any] = frozenset(
    {cls.__init__.__code__ for cls in _REFUSED} | {ObservationWrapper.reset.__code__}
)
#: How many frames up from EscGridEnv a refused wrapper may be (each wrapper in between, such
#: as those ``gymnasium.make`` adds, forwards the call in a frame or two).
_SEARCH_DEPTH = 24


def refuse_stock_wrapper() -> None:
    """Raise :class:`IncompatibleWrapper` when a stock wrapper in :data:`WHY` is what asks
    EscGridEnv (exactly that class: the variants here, which derive from it, pass). Costs a walk
    over a few frames, and reads no frame's locals unless its code is in :data:`_ASKING`."""
    frame: FrameType | None = sys._getframe(2)
    for _ in range(_SEARCH_DEPTH):
        if frame is None:
            return
        cls = type(frame.f_locals.get("self")) if frame.f_code in _ASKING else None
        if cls is not None and cls in _REFUSED:
            name = cls.__name__
            raise IncompatibleWrapper(
                f"minigrid.wrappers.{name} cannot wrap EscGridEnv: {WHY[name]}. Use "
                f"escagent.env.wrappers.{name} instead (same arguments; "
                f"from escagent.env.wrappers import {name})"
            )
        frame = frame.f_back


#: Stock wrapper name -> the EscGridEnv variant to use instead.
ALTERNATIVES: dict[str, type[Any]] = {
    "OneHotPartialObsWrapper": OneHotPartialObsWrapper,
    "RGBImgPartialObsWrapper": RGBImgPartialObsWrapper,
    "SymbolicObsWrapper": SymbolicObsWrapper,
}


def alternative(wrapper: type[Any] | str) -> type[Any] | None:
    """The EscGridEnv variant of a stock MiniGrid wrapper (class or name), or None when the stock
    one works on EscGridEnv as it is."""
    name = wrapper if isinstance(wrapper, str) else wrapper.__name__
    return ALTERNATIVES.get(name)
