"""Property tests: invariants of the dynamics under random action sequences on every level."""

from __future__ import annotations

from escagent.env import make
from escagent.env.objects import Button, Crate
from escagent.levels import builtin_names
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

LEVELS = builtin_names()


def _count(text: str, letters: str) -> int:
    return sum(text.count(ch) for ch in letters)


def _check_invariants(level: str, seed: int, actions: list[int]) -> None:
    env = make(level)
    env.reset(seed=seed)
    text = env.grid_text()
    crates = _count(text, "cK")
    keys, key_doors = _count(text, "k"), _count(text, "t")
    for action in actions:
        env.step(action)
        text = env.grid_text()
        x, y = env.agent_pos
        under = text.split("\n")[y][x]
        assert under in ".fpDg", f"agent stands on {under!r} at {(x, y)} in {level}"
        assert _count(text, "cK") == crates, "crates are conserved"
        assert _count(text, "k") <= keys and _count(text, "t") <= key_doors
        keys, key_doors = _count(text, "k"), _count(text, "t")
        covered = {id(obj.under) for obj in env.grid.grid if isinstance(obj, Crate)}
        for button in env._buttons:
            assert button.active == (id(button) in covered), "button active iff covered"
        for obj in env.grid.grid:
            if isinstance(obj, Crate):
                assert not isinstance(obj.under, Crate)
                assert obj.under is None or isinstance(obj.under, Button) or obj.under.can_overlap()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    level=st.sampled_from(LEVELS),
    seed=st.integers(0, 1000),
    # forward-heavy sequences reach the interesting objects more often than uniform ones
    actions=st.lists(st.sampled_from([0, 1, 2, 2, 2]), min_size=1, max_size=400),
)
def test_invariants_hold_under_random_actions(level: str, seed: int, actions: list[int]) -> None:
    _check_invariants(level, seed, actions)


def test_invariants_on_long_walks_of_the_crate_levels() -> None:
    import numpy as np

    rng = np.random.default_rng(1)
    for level in ("lvl_4", "lvl_9", "lvl_12", "lvl_13a", "lvl_13b"):
        for _ in range(3):
            _check_invariants(level, 0, rng.choice([0, 1, 2, 2, 2], size=1500).tolist())
