"""``EscGrid-Gen-v0``: a fresh generated level at every reset (procgen style).

``gymnasium.make("EscGrid-Gen-v0", mechanics="crate_button,key_keydoor", size="12x12")`` draws,
at each ``reset(seed=s)``, a verified level of the generator's ``train`` split (see
:mod:`escagent.levels.generate`) from the stream of ``s``: the same seed gives the same level, a
reset without a seed continues the environment's random stream. ``levels=[...]`` instead draws
uniformly from a fixed list (a shipped set: ``levels="generated:test-crate_button"``), for
evaluation on held-out layouts. ``info`` of ``reset`` names the level and its proven optimum; the
name loads the same level back wherever a level is accepted (``--level
generated:crate_button+key_keydoor@12x12/<seed>``, see :mod:`escagent.levels.drawn`; a shipped
set's member by its ``generated:<set>/<index>``).

The grid size is fixed per environment (the observation space is the grid's encoding), so one
policy can train on the whole distribution.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

from escagent.levels import Level, load_level
from escagent.levels.drawn import draw_named
from escagent.levels.generate import Spec, parse_mechanics, parse_size
from escagent.levels.generated import expand_levels
from escagent.levels.loader import GENERATED_PREFIX

from .escgrid import EscGridEnv

#: Levels kept per environment (a draw costs a few oracle searches; replays of a seed are free).
_CACHE = 256


class GeneratedEscGridEnv(EscGridEnv):
    """EscGridEnv whose level is redrawn at each reset (see the module docstring).

    Args:
        mechanics: comma-separated mechanics (or a tuple) every drawn level needs.
        size: ``"WxH"`` (8..22 each).
        split: the generator split to draw from (``train``; ``test`` for held-out draws).
        levels: a list of level references or one set reference; replaces the generator.
        min_steps / max_steps_optimal: bounds on the drawn levels' proven optimum.
        max_steps: episode step limit (default the levels' 1000).
    """

    def __init__(
        self,
        mechanics: str | tuple[str, ...] = "crate_button",
        size: str = "12x12",
        *,
        split: str = "train",
        levels: str | list[str] | tuple[str, ...] | None = None,
        min_steps: int = 1,
        max_steps_optimal: int | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self._pool: list[Level] | None = None
        self._spec: Spec | None = None
        if levels is not None:
            refs = expand_levels([levels] if isinstance(levels, str) else list(levels))
            self._pool = [load_level(r) for r in refs]
            sizes = {(lv.width, lv.height) for lv in self._pool}
            if len(sizes) != 1:
                raise ValueError(
                    f"EscGrid-Gen-v0: levels of one size only (one observation space), got "
                    f"{sorted(sizes)}"
                )
            first = self._pool[0]
        else:
            mech = mechanics if isinstance(mechanics, str) else ",".join(mechanics)
            width, height = parse_size(size)
            self._spec = Spec(
                parse_mechanics(mech),
                width,
                height,
                split=split,  # type: ignore[arg-type]
                min_steps=min_steps,
                max_steps=max_steps_optimal,
            )
            first = self._draw(0)
        self._cache: OrderedDict[int, Level] = OrderedDict()
        super().__init__(first, max_steps=max_steps, render_mode=render_mode, **kwargs)

    def _draw(self, level_seed: int) -> Level:
        assert self._spec is not None
        level, report = draw_named(self._spec, level_seed)
        if level is None:
            raise RuntimeError(
                f"EscGrid-Gen-v0: no verified level in {report.draws} draws from seed "
                f"{level_seed} ({dict(report.rejected)}); use a larger size or fewer mechanics"
            )
        return level

    def _level_for(self, level_seed: int) -> Level:
        if self._pool is not None:
            return self._pool[level_seed % len(self._pool)]
        got = self._cache.get(level_seed)
        if got is None:
            got = self._draw(level_seed)
            self._cache[level_seed] = got
            if len(self._cache) > _CACHE:
                self._cache.popitem(last=False)
        return got

    def _gen_grid(self, width: int, height: int) -> None:
        # reset() has seeded np_random: the level is drawn from it, then built as usual
        self.level = self._level_for(int(self.np_random.integers(2**31 - 1)))
        super()._gen_grid(width, height)

    def reset(  # type: ignore[override]  # MiniGrid annotates with an unbound TypeVar
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        info["level"] = self.level.name
        info["optimal_steps"] = self.level.optimal_steps
        return obs, info


def make_distribution(spec: str, **kwargs: Any) -> GeneratedEscGridEnv:
    """The environment of a distribution reference: ``generated:<mechanics>@<WxH>`` (fresh
    train-split levels, mechanics joined by ``+`` or ``,``), ``generated:<set>`` (a shipped set) or
    comma-separated level references (drawn uniformly)."""
    body = spec.removeprefix(GENERATED_PREFIX)
    if spec.startswith(GENERATED_PREFIX) and "@" in body:
        mechanics, _, size = body.partition("@")
        return GeneratedEscGridEnv(mechanics.replace("+", ","), size, **kwargs)
    refs = [r.strip() for r in spec.split(",") if r.strip()]
    return GeneratedEscGridEnv(levels=refs, **kwargs)


__all__ = ["GeneratedEscGridEnv", "make_distribution"]
