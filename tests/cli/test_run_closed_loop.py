"""`escagent run` for the closed-loop agents: live turns, the summary table, --json, --save."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from escagent.cli import app

GO_TO_GOAL = json.dumps([{"actions": [{"skill": "go_to", "x": 19, "y": 8}]}])
BLOCKED_THEN_GOAL = json.dumps(
    [
        {"reasoning": "up", "actions": [{"skill": "step", "direction": "up", "n": 12}]},
        {"actions": [{"skill": "go_to", "x": 19, "y": 8}]},
    ]
)


def invoke(*args: str):
    return CliRunner().invoke(app, ["run", *args], catch_exceptions=False)


def test_feedback_json_summary_has_turns_and_budgets(tmp_path: Path) -> None:
    result = invoke(
        "--agent",
        "feedback",
        "--level",
        "lvl_1",
        "--backend",
        "scripted",
        "--backend-opt",
        f"replies={BLOCKED_THEN_GOAL}",
        "--format",
        "json",
        "--png",
        str(tmp_path / "final.png"),
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output.strip().splitlines()[-1])
    assert data["completed"] and data["agent"] == "feedback" and data["turns"] == 2
    assert set(data["actions"]) <= {0, 1, 2}
    assert data["budgets"]["used"]["llm_calls"] == 2
    assert data["budgets"]["limits"]["env_steps"] == 300
    assert (tmp_path / "final.png").is_file()


def test_feedback_live_view_and_saved_episode(tmp_path: Path) -> None:
    result = invoke(
        "--agent",
        "feedback",
        "--level",
        "lvl_1",
        "--backend",
        "scripted",
        "--backend-opt",
        f"replies={BLOCKED_THEN_GOAL}",
        "--no-png",
        "--out",
        str(tmp_path / "ep"),
    )
    assert result.exit_code == 0, result.output
    out = result.output
    assert "turn 1" in out and "turn 2" in out
    assert "reasoning: up" in out and "asked: step(direction=up, n=12)" in out
    assert "edge" in out  # the reporter said what blocked the agent
    assert "calls [#" + "." * 19 + "] 1/30" in out  # drawn against the call budget
    assert "goal reached" in out and "stopped because" in out
    record = json.loads((tmp_path / "ep" / "record.json").read_text())
    assert record["completed"] and len(record["turns"]) == 2
    gif = (tmp_path / "ep" / "episode.gif").read_bytes()
    assert gif[:6] in (b"GIF89a", b"GIF87a")


def test_discovery_json_adds_world_model_fields(tmp_path: Path) -> None:
    result = invoke(
        "--agent",
        "discovery",
        "--level",
        "lvl_1",
        "--backend",
        "scripted",
        "--backend-opt",
        f"replies={GO_TO_GOAL}",
        "--memory-db",
        str(tmp_path / "m.db"),
        "--memory",
        "cli",
        "--format",
        "json",
        "--no-png",
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output.strip().splitlines()[-1])
    assert data["discoveries"] == ["goal(green)"]
    assert data["world_model_precision"] == 1.0 and data["world_model_recall"] == 0.5


def test_discovery_prints_world_model_beside_gold(tmp_path: Path) -> None:
    result = invoke(
        "--agent",
        "discovery",
        "--level",
        "lvl_1",
        "--backend",
        "scripted",
        "--backend-opt",
        f"replies={GO_TO_GOAL}",
        "--memory-db",
        str(tmp_path / "m.db"),
        "--no-png",
    )
    assert result.exit_code == 0, result.output
    assert "gold rules of lvl_1" in result.output
    assert "The agent can walk onto brown cells and through them." in result.output
    assert "discovered world model" in result.output


def test_unknown_interface_is_a_clear_error() -> None:
    result = invoke(
        "--agent",
        "feedback",
        "--level",
        "lvl_1",
        "--actions",
        "teleport",
        "--backend",
        "scripted",
        "--no-png",
    )
    assert result.exit_code == 2
    assert "unknown action interface 'teleport'" in result.output


def test_curriculum_carries_one_memory_across_levels(tmp_path: Path) -> None:
    probe_brown = json.dumps([{"actions": [{"skill": "probe", "x": 3, "y": 8}]}])
    result = CliRunner().invoke(
        app,
        [
            "curriculum",
            "--level",
            "lvl_1",
            "--level",
            "lvl_3",
            "--backend",
            "scripted",
            "--backend-opt",
            f"replies={probe_brown}",
            "--backend-opt",
            "when_exhausted=repeat",
            "--memory-db",
            str(tmp_path / "m.db"),
            "--llm-calls",
            "1",
            "--score-levels",
            "generated:test-false_wall/000",
            "--format",
            "json",
        ],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.output
    first, second = json.loads(result.output.strip().splitlines()[-1])
    held = first["world_model_prediction_held_out"]
    assert held["levels"] == ["generated:test-false_wall/000"] and held["interaction_steps"] > 0
    assert first["world_model_prediction"]["levels"] == ["lvl_1"]
    assert (first["level"], second["level"]) == ("lvl_1", "lvl_3")
    assert first["discoveries"] == ["passable(brown)"] and second["discoveries"] == []
    assert second["world_model_recall"] > 0  # lvl_3 starts with what lvl_1 verified


def test_cache_replays_an_episode_without_model_calls(tmp_path: Path) -> None:
    cache = str(tmp_path / "calls.db")
    args = [
        "--agent",
        "feedback",
        "--level",
        "lvl_1",
        "--backend",
        "random",
        "--llm-calls",
        "3",
        "--seed",
        "4",
        "--format",
        "json",
        "--no-png",
        "--cache",
        cache,
    ]
    first = invoke(*args, "--cache-mode", "write")
    assert first.exit_code == 0, first.output
    again = invoke(*args, "--cache-mode", "read")
    assert again.exit_code == 0, again.output
    a = json.loads(first.output.strip().splitlines()[-1])
    b = json.loads(again.output.strip().splitlines()[-1])
    a.pop("seconds"), b.pop("seconds")
    assert a == b and a["llm_calls"] == 3
    # a different seed is not in the cache: read mode refuses to call the model
    missing = invoke(*[x if x != "4" else "5" for x in args], "--cache-mode", "read")
    assert missing.exit_code == 1 and "cache" in missing.output.lower()
