"""Experiments: config files, grid expansion, the SQLite episode store and the sweep runner.

- :mod:`.config`: the pydantic-validated YAML/TOML experiment config (:func:`load_config`).
- :mod:`.grid`: expansion into cells with stable keys (:func:`expand`).
- :mod:`.store`: the episode database (:class:`EpisodeStore`).
- :mod:`.runner`: :func:`plan` and :func:`run_sweep` with N worker processes, resumable.
- :mod:`.report`: ``escagent report``: tables, figures, media and comparisons from a database.
"""

from .config import (
    AgentSpec,
    Axes,
    ConfigError,
    ExperimentConfig,
    ModelSpec,
    Seeds,
    load_config,
    parse_config,
    shipped_configs,
)
from .grid import CONDITIONS, Cell, cell_key, expand, units
from .runner import SweepPlan, SweepResult, default_db, plan, run_sweep
from .store import EpisodeStore, StoreError

__all__ = [
    "CONDITIONS",
    "AgentSpec",
    "Axes",
    "Cell",
    "ConfigError",
    "EpisodeStore",
    "ExperimentConfig",
    "ModelSpec",
    "Seeds",
    "StoreError",
    "SweepPlan",
    "SweepResult",
    "cell_key",
    "default_db",
    "expand",
    "load_config",
    "parse_config",
    "plan",
    "run_sweep",
    "shipped_configs",
    "units",
]
