"""Episode media: a GIF per episode and the thesis' overlay picture per level and condition.

Both replay the recorded actions in a fresh environment reset with the episode's seed (the same
seed draws the same goal on ``*_rand`` levels), so they need nothing but the stored record. The
overlay draws every episode of one level and condition over the level's initial frame: each
agent path as a semi-transparent line through the cells it visited (green when the episode
reached the goal, red otherwise, slightly offset per episode so overlapping paths stay visible).
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from escagent.media import GIF_TILE, Progress, frame_indices

from .data import Episode

OVERLAY_TILE = 24


def slug(text: str) -> str:
    """A file-name-safe version of ``text``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-")[:120] or "x"


def _env_for(episode: Episode) -> Any:
    from escagent.env import make

    record = json.loads(episode.record_json) if episode.record_json else {}
    random_goal = bool(record.get("config", {}).get("random_goal", True))
    max_steps = record.get("budgets", {}).get("max_steps")
    env = make(episode.level, random_goal=random_goal, max_steps=max_steps)
    env.reset(seed=episode.seed)
    return env


def replay(
    episode: Episode, frame_indices: Iterable[int] = (), tile: int = GIF_TILE
) -> tuple[list[tuple[int, int]], list[np.ndarray]]:
    """Agent positions of every state (initial first) and the frames of the states listed in
    ``frame_indices``."""
    env = _env_for(episode)
    wanted = set(frame_indices)
    positions = [tuple(env.agent_pos)]
    frames = [env.get_full_render(False, tile)] if 0 in wanted else []
    for i, action in enumerate(episode.actions, start=1):
        env.step(action)
        positions.append(tuple(env.agent_pos))
        if i in wanted:
            frames.append(env.get_full_render(False, tile))
    return [(int(x), int(y)) for x, y in positions], frames


def episode_gif(episode: Episode, path: Path, max_frames: int = 60) -> Path:
    """Write the episode as an animated GIF: cells of :data:`GIF_TILE` pixels, a caption per frame
    (step, planner turn, action, events), the last frame held longer."""
    from escagent.media import replay_frames, turn_of_action, write_gif

    record = json.loads(episode.record_json) if episode.record_json else {}
    frames = replay_frames(
        episode.level,
        episode.seed,
        episode.actions,
        keep=frame_indices(len(episode.actions) + 1, max_frames),
        tile=GIF_TILE,
        random_goal=bool(record.get("config", {}).get("random_goal", True)),
        max_steps=record.get("budgets", {}).get("max_steps"),
        turns=turn_of_action(record["turns"]) if record.get("turns") else None,
    )
    return write_gif(frames, path)


def episode_gifs(
    episodes: Sequence[Episode],
    folder: Path,
    max_frames: int = 60,
    progress: Progress | None = None,
) -> list[Path]:
    """One GIF per episode: ``folder/<level>/<condition>-seed<seed>-<key>.gif``; ``progress(done,
    total, name)`` is told after each one."""
    out = []
    for i, e in enumerate(episodes, start=1):
        name = f"{slug(e.condition())}-seed{e.seed}-{e.key[:8]}.gif"
        out.append(episode_gif(e, folder / slug(e.level) / name, max_frames))
        if progress is not None:
            progress(i, len(episodes), name)
    return out


def overlay(episodes: Sequence[Episode], path: Path, title: str) -> Path:
    """All ``episodes`` (one level) layered over the initial frame of the first one."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    first = episodes[0]
    _, frames = replay(first, [0], OVERLAY_TILE)
    background = frames[0] if frames else _env_for(first).get_full_render(False, OVERLAY_TILE)
    n = len(episodes)
    alpha = float(min(0.6, max(0.08, 2.5 / n)))
    rng = np.random.default_rng(0)
    fig, ax = plt.subplots(figsize=(6.4, 6.8))
    ax.imshow(background)
    solved = 0
    for e in episodes:
        positions, _ = replay(e)
        jitter = rng.uniform(-0.25, 0.25, size=2)
        xs = [(x + 0.5 + jitter[0]) * OVERLAY_TILE for x, _ in positions]
        ys = [(y + 0.5 + jitter[1]) * OVERLAY_TILE for _, y in positions]
        colour = "lime" if e.completed else "red"
        solved += e.completed
        ax.plot(xs, ys, color=colour, alpha=alpha, linewidth=2)
        ax.plot(xs[-1:], ys[-1:], marker="x", color=colour, alpha=min(1.0, alpha * 2))
    ax.set_axis_off()
    seeds = {e.seed for e in episodes}
    goal_note = ""
    if first.level.endswith("_rand") and len(seeds) > 1:
        goal_note = f"; background: seed {first.seed}'s goal"
    ax.set_title(f"{title}\n{n} episodes, {solved} reached the goal{goal_note}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def overlays(
    episodes: Sequence[Episode], folder: Path, progress: Progress | None = None
) -> list[Path]:
    """One overlay per level and condition: ``folder/<level>/<condition>.png``; ``progress(done,
    total, name)`` after each (every episode of the group is replayed)."""
    groups: dict[tuple[str, str], list[Episode]] = defaultdict(list)
    for e in episodes:
        groups[(e.level, e.condition())].append(e)
    out = []
    for (level, condition), group in groups.items():
        path = folder / slug(level) / f"{slug(condition)}.png"
        out.append(overlay(group, path, f"{level}: {condition}"))
        if progress is not None:
            progress(len(out), len(groups), f"{level}: {condition}")
    return out
