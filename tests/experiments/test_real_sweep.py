"""A small real sweep on the embedded model (2 levels x 2 agents x 2 seeds) and its report."""

from __future__ import annotations

from pathlib import Path

import pytest

from escagent.experiments import EpisodeStore, expand, parse_config, run_sweep
from escagent.experiments.report import build_report
from escagent.types import EpisodeRecord

GRID = {
    "name": "real-small",
    "levels": ["lvl_1", "lvl_5"],
    "seeds": [0, 1],
    "agents": [
        {
            "name": "single-shot",
            "options": {"encoding": "text", "plan_chars": 24, "max_actions": 6, "timeout_s": 240.0},
        },
        {"name": "random", "options": {"max_steps": 100}},
    ],
    "axes": {
        "models": [{"label": "gemma3-270m", "backend": "llamacpp", "options": {"n_threads": 1}}]
    },
}


@pytest.mark.slow
def test_real_embedded_sweep_and_report(tmp_path: Path) -> None:
    config = parse_config(GRID)
    db = tmp_path / "real.sqlite"
    result = run_sweep(config, db, workers=1)
    assert result.failed == 0, result.failures
    assert result.finished == len(expand(config)) == 8
    store = EpisodeStore(db, create=False)
    rows = list(store.episodes())
    store.close()
    single = [r for r in rows if r["agent"] == "single-shot"]
    assert len(single) == 4 and {r["model"] for r in single} == {"gemma3-270m"}
    for row in single:
        record = EpisodeRecord.model_validate_json(str(row["record"]))
        call = record.turns[0].call
        assert call is not None and call.backend == "llamacpp" and call.output_tokens > 0
        assert call.error_kind is None, f"{call.error_kind}: {call.error}"
        assert row["llm_calls"] == 1 and row["input_tokens"] > 100
    made = build_report(db, tmp_path / "report", gif_frames=8)
    out = tmp_path / "report"
    for name in ("by_level", "by_agent", "by_model", "efficiency", "comparisons"):
        assert (out / "tables" / f"{name}.md").is_file() and (
            out / "tables" / f"{name}.csv"
        ).is_file()
    for name in ("completion_by_level", "interaction_by_level", "completion_by_agent"):
        assert (out / "figures" / f"{name}.png").is_file()
    assert len(made.gifs) == 8 and len(made.overlays) == 4
    assert made.headline_headers[:3] == ["level", "single-shot", "random"]
