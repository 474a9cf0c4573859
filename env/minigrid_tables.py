"""Register EscGridEnv's object types and colours with MiniGrid's public tables.

The additions are strictly additive: existing indices keep their values and ``COLOR_NAMES`` (which
stock environments sample random colours from) is left alone, so every other MiniGrid environment in
the same process behaves exactly as before (a test checks a stock environment after this import).
"""

from __future__ import annotations

import numpy as np
from minigrid.core import constants as mg

from escagent.vocab import NEW_COLOURS, NEW_OBJECT_TYPES


def register_with_minigrid() -> None:
    """Add EscGridEnv's object types and colours to MiniGrid's tables (idempotent, additive)."""
    for colour, rgb in NEW_COLOURS.items():
        if colour not in mg.COLOR_TO_IDX:
            idx = max(mg.COLOR_TO_IDX.values()) + 1
            mg.COLOR_TO_IDX[colour] = idx
            mg.IDX_TO_COLOR[idx] = colour
        if colour not in mg.COLORS:
            mg.COLORS[colour] = np.array(rgb)
    for obj_type in NEW_OBJECT_TYPES:
        if obj_type not in mg.OBJECT_TO_IDX:
            idx = max(mg.OBJECT_TO_IDX.values()) + 1
            mg.OBJECT_TO_IDX[obj_type] = idx
            mg.IDX_TO_OBJECT[idx] = obj_type
