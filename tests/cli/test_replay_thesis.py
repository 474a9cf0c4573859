"""``escagent replay-thesis`` end to end on the thesis' two recorded-run files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from escagent.cli import app
from escagent.metrics.anchors import strip_notes
from tests import reference as vendored

runner = CliRunner()


@pytest.fixture(scope="module")
def files(reference: Path) -> list[str]:
    return [str(reference / "thesis_runs.json"), str(reference / "thesis_lvl5_runs.json")]


def test_json_reproduces_every_published_count(reference: Path, files: list[str]) -> None:
    result = runner.invoke(app, ["replay-thesis", *files, "--format", "json", "--check"])
    assert result.exit_code == 0, result.output
    ours = json.loads(result.stdout)
    published = strip_notes(json.loads((reference / "thesis_results.json").read_text()))
    assert ours == {k: published[k] for k in ("llm_single_shot", "llm_lvl5_variants")}
    assert list(ours["llm_single_shot"]) == [
        "byAffs",
        "byLevel",
        "byEncoding",
        "byPrompt",
        "byModel",
    ]


def test_the_vendored_xz_files_replay_as_the_readme_says() -> None:
    """The README's command in a fresh clone: the compressed copies in tests/data/reference."""
    files = [str(vendored.VENDORED / f"{n}.json.xz") for n in ("thesis_runs", "thesis_lvl5_runs")]
    result = runner.invoke(app, ["replay-thesis", *files, "--check"], env={"COLUMNS": "120"})
    assert result.exit_code == 0, result.output
    assert "all 20 rows match the thesis" in result.stdout


def test_a_broken_xz_file_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "runs.json.xz"
    bad.write_bytes(b"not xz at all")
    result = runner.invoke(app, ["replay-thesis", str(bad)])
    assert result.exit_code != 0
    assert "not a valid xz file" in result.output


def test_tables_side_by_side(files: list[str]) -> None:
    result = runner.invoke(app, ["replay-thesis", files[1]], env={"COLUMNS": "120"})
    assert result.exit_code == 0, result.output
    assert "llm_lvl5_variants" in result.stdout and "llm_single_shot" not in result.stdout
    assert "78 / 78" in result.stdout and "✓ match" in result.stdout
    assert "all 5 rows match the thesis" in result.stdout


def test_a_subset_of_runs_is_reported_as_mismatch(reference: Path, tmp_path: Path) -> None:
    runs = json.loads((reference / "thesis_runs.json").read_text())
    subset = tmp_path / "subset.json"
    subset.write_text(json.dumps(runs[:40]))
    result = runner.invoke(app, ["replay-thesis", str(subset)], env={"COLUMNS": "120"})
    assert result.exit_code == 0, result.output
    assert "✗" in result.stdout and "rows differ from the thesis" in result.stdout
    checked = runner.invoke(app, ["replay-thesis", str(subset), "--check", "--format", "json"])
    assert checked.exit_code == 1
    assert (
        sum(v["Total"] for v in json.loads(checked.stdout)["llm_single_shot"]["byAffs"].values())
        == 40
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("{not json", "not valid JSON"),
        ('{"runs": []}', "expected a JSON list of runs"),
        ('[{"lvl": "lvl_1", "meta": {}, "solution": [2]}]', "fits no thesis experiment"),
        ('[{"lvl": "lvl_1", "meta": {}, "solution": [2, 7]}]', "solution[1] = 7 is not an action"),
        ('[{"meta": {}, "solution": []}]', "lvl: Field required"),
        (
            '[{"lvl": "lvl_99", "meta": {"exp": "exp1", "prompt": "base", "model": "qwen", '
            '"encoding": "text"}, "solution": [2]}]',
            "unknown level 'lvl_99'",
        ),
    ],
)
def test_bad_files_give_a_clear_error(tmp_path: Path, content: str | None, message: str) -> None:
    path = tmp_path / "runs.json"
    if content is not None:
        path.write_text(content)
    result = runner.invoke(app, ["replay-thesis", str(path)])
    assert result.exit_code == 2
    assert message in result.stderr
    assert "Traceback" not in result.output
