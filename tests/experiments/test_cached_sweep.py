"""A sweep re-run behind the record/replay cache makes no model call and gives the same episodes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from escagent.experiments import parse_config
from escagent.experiments.runner import run_sweep
from escagent.experiments.store import EpisodeStore
from escagent.types import EpisodeRecord


def _config(cache: Path, mode: str) -> dict[str, Any]:
    return {
        "name": "cached",
        "levels": ["lvl_1", "lvl_3"],
        "seeds": {"start": 0, "count": 2},
        "agents": [{"name": "feedback", "options": {"llm_calls": 3, "actions": "udlr"}}],
        "axes": {
            "models": [
                {
                    "label": "random-planner",
                    "backend": "cached",
                    "options": {"inner": "random", "path": str(cache), "mode": mode},
                }
            ]
        },
    }


def _records(db: Path) -> dict[tuple[str, int], EpisodeRecord]:
    store = EpisodeStore(db)
    try:
        return {
            (r["level"], r["seed"]): EpisodeRecord.model_validate_json(str(r["record"]))
            for r in store.episodes()
        }
    finally:
        store.close()


def test_replayed_sweep_reproduces_the_recorded_one(tmp_path: Path) -> None:
    cache = tmp_path / "calls.sqlite"
    first = run_sweep(parse_config(_config(cache, "write")), tmp_path / "a.sqlite")
    # read mode answers only from the cache: a call it has not recorded fails the episode
    again = run_sweep(parse_config(_config(cache, "read")), tmp_path / "b.sqlite")
    assert first.finished == again.finished == 4 and first.failed == again.failed == 0
    recorded, replayed = _records(tmp_path / "a.sqlite"), _records(tmp_path / "b.sqlite")
    assert recorded.keys() == replayed.keys()
    for key, record in recorded.items():
        other = replayed[key]
        assert (other.actions, other.completed, other.llm_calls) == (
            record.actions,
            record.completed,
            record.llm_calls,
        )
        assert [t.call.raw for t in other.turns if t.call] == [
            t.call.raw for t in record.turns if t.call
        ]
        assert all(t.call is not None and t.call.cached for t in other.turns)
