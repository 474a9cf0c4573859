"""Bad files and options (issue 18): a clear error naming the file or field, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from escagent.levels import LevelError, load_level
from escagent.levels.load import MAX_LEVEL_BYTES
from typer.testing import CliRunner

from escagent.cli import app
from escagent.experiments import ConfigError, expand, load_config


def _invoke(*args: str) -> Any:
    return CliRunner().invoke(app, list(args))


def _level_text() -> str:
    return load_level("lvl_1").to_text()


# ----------------------------------------------------------------------------- level files


def test_broken_level_files_are_named_and_refused(tmp_path: Path) -> None:
    cases = {
        "binary.level": (b"\x00\x01\x02name: x\n", "NUL bytes"),
        "latin1.level": (_level_text().replace("name", "n\xe4me", 1).encode("latin-1"), ":2:"),
        "huge.level": (b"name: x\ngrid:\n" + b"z" * (MAX_LEVEL_BYTES + 10), "larger than"),
    }
    (tmp_path / "folder.level").mkdir()
    for name, (data, _why) in cases.items():
        (tmp_path / name).write_bytes(data)
    cases["folder.level"] = (b"", "is a folder")
    for name, (_, why) in cases.items():
        path = tmp_path / name
        with pytest.raises(LevelError, match="cannot load level") as err:
            load_level(path)
        assert why in str(err.value) and str(path) in str(err.value)
        show = ["levels", "show", "--level", str(path)]
        run = ["run", "--agent", "random", "--level", str(path), "--no-png"]
        for command in (show, run):
            result = _invoke(*command)
            assert result.exit_code == 2 and str(path) in result.output, (name, result.output)
            assert "Traceback" not in result.output


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.level"
    path.write_bytes(b"\xef\xbb\xbf" + _level_text().encode("utf-8"))
    assert load_level(path).name == "lvl_1"


def test_the_problems_of_a_file_of_junk_are_capped(tmp_path: Path) -> None:
    path = tmp_path / "junk.level"
    path.write_text("name: x\ngrid:\n" + ("q" * 40 + "\n") * 3000, encoding="utf-8")
    with pytest.raises(LevelError) as err:
        load_level(path)
    message = str(err.value)
    assert "stopped after 200 of" in message and len(message) < 10_000


# ----------------------------------------------------------------------------- sweep configs


def _config(tmp_path: Path, agent: Any, **fields: Any) -> Path:
    data = {"name": "bad", "levels": ["lvl_1"], "agents": [agent], **fields}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("agent", "fields", "why"),
    [
        ("random", {"seeds": [-1]}, "seeds"),
        ("random", {"seeds": {"start": -3, "count": 2}}, "seeds.start"),
        ("random", {"seeds": [2**40]}, "seeds"),
        ("random", {"seeds": {"start": 2**31 - 2, "count": 5}}, "passes"),
        ({"name": "feedback", "options": {"nlwm": "bogus"}}, {}, "nlwm must be one of"),
        ({"name": "single-shot", "options": {"prompt": "bogus"}}, {}, "prompt"),
        ({"name": "random", "options": {"max_steps": "lots"}}, {}, "options.max_steps: 'lots'"),
        ({"name": "feedback", "options": {"env_steps": -5}}, {}, "refuses its options"),
        ("feedback", {"axes": {"world_models": ["bogus"]}}, "nlwm must be one of"),
    ],
)
def test_configs_that_would_fail_at_run_time_fail_at_load_time(
    agent: Any, fields: dict[str, Any], why: str, tmp_path: Path
) -> None:
    path = _config(tmp_path, agent, **fields)
    with pytest.raises(ConfigError, match="problem") as err:
        load_config(path)
    assert why in str(err.value)
    result = _invoke("sweep", str(path), "--dry-run")
    assert result.exit_code == 2 and "Traceback" not in result.output


def test_duplicate_yaml_keys_and_bad_set_values_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "dup.yaml"
    path.write_text("name: a\nlevels: [lvl_1]\nagents: [random]\nname: b\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"line 4.*'name' is given twice"):
        load_config(path)
    good = _config(tmp_path, "random")
    result = _invoke("sweep", str(good), "--dry-run", "--set", "seeds=[1, 2")
    assert result.exit_code == 2 and "not YAML" in result.output
    assert "Traceback" not in result.output


def test_relative_level_paths_are_read_beside_the_config(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "exp"
    folder.mkdir()
    (folder / "mine.level").write_text(_level_text(), encoding="utf-8")
    path = folder / "c.yaml"
    path.write_text("name: c\nlevels: [mine.level]\nagents: [random]\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # elsewhere: the level is still found where the config is
    config = load_config(path)
    assert load_level(expand(config)[0].level).name == "lvl_1"


# ----------------------------------------------------------------------------- the CLI


@pytest.mark.parametrize(
    ("args", "why"),
    [
        (["--seed", "-1"], "--seed"),
        (["--max-steps", "0"], "--max-steps"),
        (["--agent", "feedback", "--backend", "scripted", "--backend-opt", "bogus=1"], "bogus"),
    ],
)
def test_bad_run_options_are_clear_errors(args: list[str], why: str) -> None:
    result = _invoke("run", "--agent", "random", "--no-png", *args)
    assert result.exit_code == 2, result.output
    assert why in result.output and "Traceback" not in result.output


def test_memory_import_counts_each_rule_once_and_refuses_bad_files(tmp_path: Path) -> None:
    db = tmp_path / "m.sqlite"
    copies = tmp_path / "copies.json"
    copies.write_text(json.dumps(["passable(brown)"] * 550_000), encoding="utf-8")
    result = _invoke("memory", "import", str(copies), "--memory-db", str(db))
    assert result.exit_code == 0 and "imported 1 rule(s)" in result.output, result.output
    bad = {
        "nested.json": ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        "binary.json": (b"\x89PNG\r\n\x1a\n\xff\xfe", "not UTF-8"),
        "version.json": (json.dumps({"version": "x", "rules": []}), "'version'"),
    }
    for name, (data, why) in bad.items():
        path = tmp_path / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        result = _invoke("memory", "import", str(path), "--memory-db", str(db))
        assert result.exit_code == 2 and why in result.output, (name, result.output)
        assert "Traceback" not in result.output
