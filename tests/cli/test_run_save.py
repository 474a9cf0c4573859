"""`escagent run --save/--record/--png`: the record is written first and no picture step can lose
it; an episode that executed no action still saves a record, a (still) GIF and the summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image
from typer.testing import CliRunner

from escagent.cli import app

#: A discovery reply whose only skill is rejected (a wall cell), so the episode executes nothing.
NOTHING = json.dumps([{"actions": [{"skill": "go_to", "x": 0, "y": 0}]}])


def invoke(*args: str):
    return CliRunner().invoke(app, ["run", *args], catch_exceptions=False)


def _no_action_args(tmp_path: Path) -> list[str]:
    return [
        "--agent", "discovery", "--level", "lvl_1", "--llm-calls", "2",
        "--backend", "scripted", "--backend-opt", f"replies={NOTHING}",
        "--backend-opt", "when_exhausted=repeat",
        "--memory-db", str(tmp_path / "m.db"),
    ]  # fmt: skip


def test_an_episode_without_actions_saves_record_gif_and_summary(tmp_path: Path) -> None:
    """The issue's case: `run --agent discovery --llm-calls 2 --save D` with no executed action
    crashed in the GIF writer after the episode, printing nothing."""
    save = tmp_path / "D"
    png = tmp_path / "run.png"
    result = invoke(*_no_action_args(tmp_path), "--out", str(save), "--png", str(png))
    assert result.exit_code == 0, result.output
    record = json.loads((save / "record.json").read_text())
    assert record["actions"] == [] and record["llm_calls"] == 2
    with Image.open(save / "episode.gif") as gif:
        assert gif.format == "GIF" and getattr(gif, "n_frames", 1) == 1
    assert f"saved {save / 'record.json'}" in result.output
    assert f"saved {save / 'episode.gif'}" in result.output
    assert "stopped because" in result.output  # the summary was printed
    with Image.open(png) as picture:  # start and end side by side (identical here)
        assert picture.width > 2 * picture.height * 0.9


def test_a_failing_picture_never_loses_the_record(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import escagent.media

    def broken(*args: object, **kwargs: object) -> Path:
        raise TypeError("the GIF writer broke")

    monkeypatch.setattr(escagent.media, "save_gif", broken)
    monkeypatch.setattr(escagent.media, "start_end_png", broken)
    save = tmp_path / "D"
    result = invoke(*_no_action_args(tmp_path), "--out", str(save), "--format", "json")
    assert result.exit_code == 0, result.output
    assert json.loads((save / "record.json").read_text())["llm_calls"] == 2
    assert "warning: could not write the GIF (TypeError: the GIF writer broke)" in result.output
    assert "warning: could not write the PNG" in result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["llm_calls"] == 2 and summary["png"] is None


def test_an_unwritable_record_path_is_refused_before_the_episode(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where a folder is expected")
    result = invoke(*_no_action_args(tmp_path), "--record", str(blocker / "r.json"), "--no-png")
    assert result.exit_code == 2 and "is a file, not a folder" in result.output
    assert "running" not in result.output  # checked before the episode started


def test_a_record_path_that_fails_after_the_episode_prints_the_record_instead(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import escagent.cli.run

    def broken(record: object, path: Path) -> Path:
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(escagent.cli.run, "write_record", broken)
    result = invoke(*_no_action_args(tmp_path), "--record", str(tmp_path / "r.json"), "--no-png")
    assert result.exit_code == 2
    assert "could not write the record to" in result.output
    assert "the full record follows" in result.output
    start = result.stdout.index('{\n  "level"')
    record = json.loads(result.stdout[start:])
    assert record["level"] == "lvl_1" and record["llm_calls"] == 2


def test_without_png_the_picture_goes_into_the_out_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run told where to save (--out D) wrote its picture into ./out/ all the same."""
    monkeypatch.chdir(tmp_path)
    result = invoke("--agent", "oracle", "--level", "lvl_1", "--out", "D")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "D").iterdir()) == [
        "episode.gif",
        "record.json",
        "run-oracle-lvl_1.png",
    ]
    assert not (tmp_path / "out").exists()
    assert invoke("--agent", "oracle", "--level", "lvl_1").exit_code == 0
    assert (tmp_path / "out" / "run-oracle-lvl_1.png").is_file()  # no --out: out/ as before
