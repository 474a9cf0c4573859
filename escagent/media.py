"""Pictures of episodes: replay an episode's executed actions and save its frames as a GIF.

Every :class:`~escagent.types.EpisodeRecord` lists the actions the environment executed, and the
environment is deterministic given the reset seed, so any episode can be redrawn after the fact.
The sweep reports (:mod:`escagent.experiments.report.media`) use the same thinning and writer.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from escagent.types import EpisodeRecord


def frame_indices(states: int, max_frames: int) -> list[int]:
    """At most ``max_frames`` evenly spread state indices, always the first and the last."""
    if states <= max_frames:
        return list(range(states))
    picked = np.linspace(0, states - 1, max_frames).round().astype(int)
    return sorted(set(picked.tolist()))


def write_gif(frames: Sequence[np.ndarray], path: str | Path) -> Path:
    """Write ``frames`` as an animated GIF (the last frame held for a second)."""
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    durations = [120] * (len(frames) - 1) + [1000]
    iio.imwrite(path, list(frames), duration=durations, loop=0)
    return path


def replay_frames(
    record: EpisodeRecord, level: str | Path | None = None, tile: int = 12, max_frames: int = 120
) -> list[np.ndarray]:
    """Frames of the episode's states (the initial one first), evenly thinned to ``max_frames``."""
    from escagent.env import make

    env = make(level or record.level, random_goal=bool(record.config.get("random_goal", True)))
    env.reset(seed=record.seed)
    keep = set(frame_indices(len(record.actions) + 1, max_frames))
    frames = [env.get_full_render(False, tile)] if 0 in keep else []
    for i, action in enumerate(record.actions, start=1):
        env.step(action)
        if i in keep:
            frames.append(env.get_full_render(False, tile))
    return frames


def save_gif(
    record: EpisodeRecord, path: str | Path, level: str | Path | None = None, tile: int = 12
) -> Path:
    """Write the episode as an animated GIF."""
    return write_gif(replay_frames(record, level, tile), path)
