"""The thesis' RL comparator: PPO (stable-baselines3) trained on lvl_1, evaluated everywhere.

Needs the optional extra ``rl`` (torch and stable-baselines3)::

    .venv/bin/pip install -e '.[rl]'        # or: pip install 'escagent[rl]'

- :mod:`.wrappers`: the observation the policy sees (full grid encoding + direction, flattened).
- :mod:`.train`: :func:`train_ppo` (``escagent rl train``).
- :mod:`.agent`: :class:`PPOAgent`, registered as agent ``ppo``: a trained policy plays episodes
  like every other agent, so its episodes go into sweeps and reports unchanged
  (``escagent rl eval`` is a sweep of it).
"""

from __future__ import annotations

import importlib.util

INSTALL_HINT = (
    "the PPO baseline needs the optional extra 'rl' (torch, stable-baselines3): "
    ".venv/bin/pip install -e '.[rl]'  (or: pip install 'escagent[rl]')"
)


class RLUnavailable(RuntimeError):
    """torch or stable-baselines3 is not installed; the message says how to install them."""


def rl_available() -> bool:
    """Whether torch and stable-baselines3 can be imported."""
    return all(importlib.util.find_spec(m) is not None for m in ("torch", "stable_baselines3"))


def require_rl() -> None:
    """Raise :class:`RLUnavailable` with the install command when the extra is missing."""
    if not rl_available():
        raise RLUnavailable(INSTALL_HINT)


__all__ = ["INSTALL_HINT", "RLUnavailable", "require_rl", "rl_available"]
