"""``escagent report``: tables, figures, media and the headline from a sweep database."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from PIL import Image
from typer.testing import CliRunner

from escagent.cli import app
from escagent.experiments import parse_config, run_sweep
from escagent.experiments.report import ReportError, build_report, load_episodes
from escagent.experiments.report.anchors import anchors_for, level_anchors
from escagent.experiments.report.comparisons import comparison_rows
from escagent.experiments.report.media import frame_indices

from .conftest import small_grid

TABLES = ["by_level", "by_prompt", "by_model", "by_agent", "efficiency", "comparisons"]
FIGURES = [
    "completion_by_level",
    "interaction_by_level",
    "completion_by_prompt",
    "completion_by_agent",
    "efficiency_llm_cost",
    "efficiency_steps_per_optimal",
]


@pytest.fixture(scope="module")
def sweep_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    db = tmp_path_factory.mktemp("report") / "episodes.sqlite"
    result = run_sweep(parse_config(small_grid()), db, workers=2)
    assert result.finished == 12
    return db


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_report_folder_has_tables_figures_and_media(sweep_db: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    said: list[str] = []
    made = build_report(sweep_db, out, gif_frames=12, progress=said.append)
    for name in TABLES:
        assert (out / "tables" / f"{name}.md").is_file() and (
            out / "tables" / f"{name}.csv"
        ).is_file()
    for name in FIGURES:
        png = out / "figures" / f"{name}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert len(made.gifs) == 12 and all(p.suffix == ".gif" for p in made.gifs)
    with Image.open(made.gifs[0]) as gif:
        assert 2 <= gif.n_frames <= 12
        assert gif.width >= 22 * 24  # at least 24 px per cell, plus a caption band below
        assert gif.height > gif.width
    # overlays: per level and condition (random; single-shot x base/cot) = 2 levels x 3
    assert len(made.overlays) == 6
    assert {p.parent.name for p in made.overlays} == {"lvl_1", "lvl_5"}
    assert not (out / "figures" / "completion_by_model.png").exists()  # one model: no figure
    index = (out / "README.md").read_text(encoding="utf-8")
    assert "no figure by model" in index and "Two interaction measures" in index
    assert "Completion by level and agent" in index and "Thesis numbers: William Xia" in index
    assert (out / "headline.md").is_file()
    # every long step says what it is doing and how far it got, not only the GIFs
    assert "optimal step counts (the oracle's plan of each solved level)" in said
    assert any(m.startswith("optimal plans: ") for m in said)
    assert "table and figures by level" in said
    assert any(m.startswith("overlays: 6/6 (") for m in said)
    assert said[-1].startswith("GIFs: 12/12 (")


def test_report_numbers(sweep_db: Path, tmp_path: Path) -> None:
    build_report(sweep_db, tmp_path / "rep", media=False)
    rows = _csv(tmp_path / "rep" / "tables" / "by_level.csv")
    single = {r["level"]: r for r in rows if r["agent"] == "single-shot"}
    assert single["lvl_1"]["n"] == "4" and float(single["lvl_1"]["completion"]) == 1.0
    assert float(single["lvl_1"]["completion_low"]) < 1.0  # a Wilson interval, not a point
    assert single["lvl_1"]["thesis_llm_completion"] == str(round(12 / 72, 4))
    assert single["lvl_1"]["thesis_ppo_completion"] == "1.0"
    assert single["lvl_5"]["human_completion"] == "1.0"
    assert float(single["lvl_5"]["interaction"]) == 1.0  # picked the key up, opened the door
    prompts = _csv(tmp_path / "rep" / "tables" / "by_prompt.csv")
    assert {r["prompt"] for r in prompts} == {"base", "cot"}
    assert all(r["agent"] == "single-shot" for r in prompts)  # random has no prompt
    eff = {
        (r["agent"], r["level"]): r for r in _csv(tmp_path / "rep" / "tables" / "efficiency.csv")
    }
    assert eff[("single-shot", "all")]["steps_per_optimal_median"] == "1.0"  # 14 = optimal
    assert eff[("single-shot", "all")]["llm_calls_per_solved"] == "1.0"
    assert eff[("random", "all")]["llm_calls_per_solved"] == ""


def test_comparisons_use_the_stats_functions(sweep_db: Path) -> None:
    rows = comparison_rows(load_episodes(sweep_db))
    prompt = next(r for r in rows if r["axis"] == "prompt" and r["metric"] == "completion")
    assert (prompt["a"], prompt["b"], prompt["a_k"], prompt["b_k"]) == ("base", "cot", 4, 4)
    assert prompt["pairs"] == 4 and prompt["mcnemar_p"] == 1.0  # paired on level + seed
    agents = next(r for r in rows if r["axis"] == "agent" and r["metric"] == "completion")
    assert (agents["a_k"], agents["a_n"], agents["b_k"], agents["b_n"]) == (0, 4, 8, 8)
    assert agents["fisher_p"] < 0.01 and agents["chi2_yates_p"] < 0.05
    assert agents["pairs"] is None  # several single-shot episodes per level + seed


def test_cli_prints_the_headline(sweep_db: Path, tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["report", str(sweep_db), "--out", str(tmp_path / "r"), "--no-media"]
    )
    assert result.exit_code == 0, result.output
    assert "Completion by level and agent (12 episodes)" in result.output
    assert "lvl_1" in result.output and "12/72 (17%)" in result.output
    assert "single-shot" in result.output and "random" in result.output


def test_report_of_a_folder_and_errors(sweep_db: Path, tmp_path: Path) -> None:
    assert len(load_episodes(sweep_db.parent)) == 12
    with pytest.raises(ReportError, match="no finished episodes of experiment 'nope'"):
        build_report(sweep_db, tmp_path / "x", experiment="nope")
    bad = CliRunner().invoke(app, ["report", str(tmp_path / "missing.sqlite")])
    assert bad.exit_code == 2 and "no such file or folder" in bad.output


def test_anchors_match_conditions() -> None:
    lvl = level_anchors("lvl_11")
    assert lvl["thesis LLM"].completed == 0 and lvl["thesis PPO"].total == 100
    assert lvl["human"].completion == pytest.approx(0.64)
    assert level_anchors("lvl_5b", variants=True)["thesis PPO"].completed == 36
    assert level_anchors("lvl_5", variants=True)["thesis LLM"].total == 80
    assert anchors_for("world_model", "gold")["thesis LLM"].interacted == 37
    assert anchors_for("encoding", "text")["thesis LLM"].completed == 22
    assert anchors_for("model", "gemma3-270m") == {}
    summed = anchors_for("agent", "single-shot", "single-shot", ["lvl_1", "lvl_5"])
    assert summed["thesis LLM"].completed == 23 and summed["thesis LLM"].total == 144
    assert anchors_for("agent", "ppo", "ppo", ["lvl_1"])["thesis PPO"].completed == 100


def test_frame_indices_keep_first_and_last() -> None:
    assert frame_indices(5, 10) == [0, 1, 2, 3, 4]
    picked = frame_indices(1001, 60)
    assert picked[0] == 0 and picked[-1] == 1000 and len(picked) <= 60
