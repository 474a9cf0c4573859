"""Replaying the thesis' 832 recorded runs reproduces every count it published."""

from __future__ import annotations

import json
from pathlib import Path

from escagent.env import make

from escagent.metrics.anchors import anchor, anchor_source, load_anchors, strip_notes
from escagent.metrics.matrix import thesis_matrix
from escagent.metrics.recorded import SINGLE_SHOT, ScoredRun, thesis_tables
from escagent.metrics.thesis import replay_states


def _published(reference: Path) -> dict:
    return strip_notes(json.loads((reference / "thesis_results.json").read_text()))


def test_single_shot_tables_match_the_thesis_exactly(reference, thesis_scored) -> None:
    ours = thesis_tables(thesis_scored["thesis_runs"])
    assert list(ours) == [SINGLE_SHOT]
    assert ours[SINGLE_SHOT] == _published(reference)["llm_single_shot"]


def test_lvl5_variant_counts_match_the_thesis_exactly(reference, thesis_scored) -> None:
    ours = thesis_tables(thesis_scored["thesis_lvl5_runs"])
    assert ours == {"llm_lvl5_variants": _published(reference)["llm_lvl5_variants"]}


def test_both_files_together_give_both_sections(reference, thesis_scored) -> None:
    ours = thesis_tables(thesis_scored["thesis_runs"] + thesis_scored["thesis_lvl5_runs"])
    published = _published(reference)
    assert ours == {k: published[k] for k in ("llm_single_shot", "llm_lvl5_variants")}


def test_completeness_equals_each_runs_recorded_completed_flag(thesis_scored) -> None:
    runs: list[ScoredRun] = thesis_scored["thesis_runs"] + thesis_scored["thesis_lvl5_runs"]
    assert len(runs) == 832
    assert [s.score.completed for s in runs] == [s.run.completed for s in runs]


def test_incremental_matrices_equal_the_thesis_encoder_after_every_step(thesis_scored) -> None:
    # The replay re-reads the grid only after grid-changing events; check it against the prompt
    # encoder (a full re-encode) on every run that changed the grid (key, doors, crates).
    runs = [
        s.run
        for s in thesis_scored["thesis_runs"] + thesis_scored["thesis_lvl5_runs"]
        if any(v for k, v in s.score.fired.items() if k != "FalseWall")
    ]
    assert len(runs) > 50
    for run in runs:
        actions = run.solution[:300]
        _, states = replay_states(run.lvl, actions)
        env = make(run.lvl, random_goal=False)
        env.reset(seed=0)
        for action, state in zip(actions, states, strict=True):
            env.step(action)
            assert [list(r) for r in state.matrix] == thesis_matrix(env)
            assert state.agent == tuple(int(v) for v in env.agent_pos)


def test_bundled_anchors_are_the_published_numbers(reference) -> None:
    published = json.loads((reference / "thesis_results.json").read_text())
    bundled = load_anchors()
    for key, value in published.items():
        if key != "_source":
            assert bundled[key] == value, key
    assert "William Xia" in anchor_source() and "Tufts University, 2025" in anchor_source()
    assert anchor("ppo_by_level", "lvl_5") == {"Interaction": 95, "Completeness": 100, "Total": 100}
    assert "_note" not in anchor("llm_single_shot")
    bundled["llm_single_shot"]["byLevel"] = None  # a copy: the package data stays intact
    assert load_anchors()["llm_single_shot"]["byLevel"]["lvl_1"]["Total"] == 72


def test_initial_states_are_the_thesis_prompt_observations(reference) -> None:
    observations = json.loads((reference / "thesis_prompts.json").read_text())["observations"]
    for level, obs in observations.items():
        initial, _ = replay_states(level, [])
        assert str([list(r) for r in initial.matrix]) == obs["matrix"], level
