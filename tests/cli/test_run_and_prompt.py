"""``escagent run`` (any agent, agent options passed through) and ``escagent prompt show``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from escagent.env import make
from typer.testing import CliRunner

from escagent.cli import COMMAND_MODULES, app
from escagent.thesis import build_messages

runner = CliRunner()
SUMMARY_FIELDS = {
    "level",
    "agent",
    "completed",
    "steps",
    "actions",
    "plan",
    "llm_calls",
    "input_tokens",
    "output_tokens",
    "seconds",
}


def scripted(*replies: Any) -> list[str]:
    """Common options that run the agent on the scripted backend with these replies."""
    return ["--backend", "scripted", "--backend-opt", f"replies={json.dumps(list(replies))}"]


def invoke(*args: str) -> Any:
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_modules_registered() -> None:
    assert {"run", "prompt"} <= set(COMMAND_MODULES)


def test_run_json_prints_one_object(tmp_path: Path) -> None:
    png = tmp_path / "final.png"
    result = invoke(
        "run",
        "--agent",
        "single-shot",
        "--level",
        "lvl_1",
        "--seed",
        "2",
        "--format",
        "json",
        "--png",
        str(png),
        *scripted({"plan": "go right", "actionSeq": [0] * 14}),
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert set(data) >= SUMMARY_FIELDS
    assert data["completed"] is True and data["steps"] == 14 and data["actions"] == [2] * 14
    assert data["plan"] == "go right" and data["llm_calls"] == 1 and data["seed"] == 2
    assert data["png"] == str(png) and png.stat().st_size > 0


def test_agent_options_reach_the_agent(tmp_path: Path) -> None:
    record = tmp_path / "record.json"
    result = invoke(
        "run",
        "--agent",
        "single-shot",
        "--level",
        "lvl_5",
        "--nlwm",
        "gold",
        "--prompt",
        "cot",
        "--encoding=text",
        "--max-steps",
        "9",
        "--format",
        "json",
        "--no-png",
        "--record",
        str(record),
        *scripted({"plan": "p", "actionSeq": [0] * 14}),
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["steps"] == 9 and data["png"] is None
    assert any("step budget of 9" in reason for reason in data["invalid"])
    full = json.loads(record.read_text())
    assert full["config"]["nlwm"] == "gold" and full["config"]["encoding"] == "text"
    env = make("lvl_5")
    env.reset()
    sent = full["turns"][0]["call"]["messages"]
    assert sent == build_messages(env, "lvl_5", "gold", "cot", "text")


def test_human_output_shows_plan_actions_outcome(tmp_path: Path) -> None:
    png = tmp_path / "x.png"
    result = invoke(
        "run",
        "--level",
        "lvl_1",
        "--png",
        str(png),
        *scripted({"plan": "up then stop", "actionSeq": [3, 3]}),
    )
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "plan: up then stop" in out and "requested: 3 3" in out
    assert "actions (0 left, 1 right, 2 forward): 0 2 2" in out
    assert "outcome: goal not reached after 3 steps" in out and f"saved {png}" in out


def test_invalid_reply_reported_not_crashing(tmp_path: Path) -> None:
    result = invoke(
        "run", "--level", "lvl_1", "--format", "json", "--no-png", *scripted("no json here")
    )
    assert result.exit_code == 1  # no model decision at all (issue 18): said, not crashed
    data = json.loads(result.stdout)
    assert data["plan"] == "" and data["steps"] == 0
    assert data["error_kind"] == "all_calls_failed"
    assert data["invalid"][0].startswith("reply rejected (invalid_json)")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agent", "nobody"], "unknown agent 'nobody'"),
        (["--nlwm", "gold", "--level", "lvl_2"], "no gold NLWM for level 'lvl_2'"),
        (["--prompt", "fewshot"], "--prompt 'fewshot'"),
        (["--plan-chars", "many"], "--plan-chars 'many'"),
        (["--colour", "red"], "has no option --colour"),
        (["--encoding"], "needs a value"),
        (["stray"], "unexpected argument 'stray'"),
        (["--level", "no_such_level"], "no_such_level"),
        (["--backend", "nonexistent"], "unknown backend 'nonexistent'"),
        (["--backend-opt", "n_threads"], "--backend-opt takes KEY=VALUE"),
        (["--agent", "random", "--backend", "ollama"], "agent 'random' does not take --backend"),
    ],
)
def test_user_errors_are_messages_not_tracebacks(args: list[str], message: str) -> None:
    result = runner.invoke(app, ["run", "--no-png", *args])
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert message in result.stderr


def test_unreachable_backend_exit_1() -> None:
    result = runner.invoke(
        app,
        [
            "run",
            "--no-png",
            "--backend",
            "ollama",
            "--backend-opt",
            "host=http://127.0.0.1:9",
            "--model",
            "qwen2.5:14b",
            "--timeout-s",
            "5",
        ],
    )
    assert result.exit_code == 1, result.output
    assert "error:" in result.stderr and "Traceback" not in result.output


def test_other_agents_share_the_command() -> None:
    result = invoke(
        "run",
        "--agent",
        "random",
        "--level",
        "lvl_1",
        "--seed",
        "1",
        "--max-steps",
        "30",
        "--format",
        "json",
        "--no-png",
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["agent"] == "random" and data["steps"] == 30 and data["llm_calls"] == 0


def test_agent_options_listing() -> None:
    result = invoke("run", "--agent", "single-shot", "--agent-options")
    assert result.exit_code == 0
    for flag in ("--nlwm", "--prompt  (base|cot", "--encoding  (matrix|text", "--plan-chars"):
        assert flag in result.stdout


@pytest.mark.parametrize("encoding", ["matrix", "text"])
def test_prompt_show_json_is_the_exact_messages(encoding: str) -> None:
    result = invoke(
        "prompt",
        "show",
        "--level",
        "lvl_5",
        "--nlwm",
        "gold",
        "--prompt",
        "cot",
        "--encoding",
        encoding,
        "--format",
        "json",
    )
    assert result.exit_code == 0, result.output
    env = make("lvl_5")
    env.reset()
    assert json.loads(result.stdout) == build_messages(env, "lvl_5", "gold", "cot", encoding)


def test_prompt_show_plain_prints_system_then_user() -> None:
    result = invoke("prompt", "show", "--level", "lvl_1", "--encoding", "text")
    assert result.exit_code == 0
    out = result.stdout
    assert out.index("===== system =====") < out.index("===== user =====")
    assert "[Observation] The agent is located at (5, 8)." in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--nlwm", "learned"], "--nlwm must be one of none, gold"),
        (["--level", "lvl_13a", "--nlwm", "gold"], "no gold NLWM for level 'lvl_13a'"),
        (["--level", "missing_level"], "missing_level"),
    ],
)
def test_prompt_show_errors(args: list[str], message: str) -> None:
    result = runner.invoke(app, ["prompt", "show", *args])
    assert result.exit_code == 2 and message in result.stderr


def test_prompt_list() -> None:
    result = invoke("prompt", "list")
    assert (
        result.exit_code == 0
        and "thesis/nlwm_cot  (variables: obs: str, nlwm: str)" in result.stdout
    )


def test_run_help_lists_every_agent_option_with_its_description() -> None:
    from escagent.agents.registry import AGENTS, parameters, resolve

    result = runner.invoke(app, ["run", "--help"], env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    text = "\n".join(
        line.strip() for line in result.output.split("Agent options", 1)[1].splitlines()
    )
    for agent in AGENTS:
        section = text.split(f"--agent {agent}\n", 1)[1].split("--agent ", 1)[0]
        for name, param in parameters(resolve(agent)).named.items():
            if name in ("backend", "model", "backend_options", "max_steps"):
                continue  # common options, listed above
            # a closed-loop agent's step budget is the common --max-steps (the one grammar)
            flag = "--max-steps:" if name == "env_steps" else f"--{name.replace('_', '-')}:"
            assert flag in section, f"{agent}: {flag} missing from run --help"
            assert param.help.replace("``", "")[:30] in section


@pytest.mark.parametrize(
    ("args", "guess"),
    [
        (["--levle", "lvl_2"], "did you mean --level?"),
        (["--nlwn", "gold"], "did you mean --nlwm?"),
        (["--agent", "explorer", "--memory", "x", "--max-expansion", "5"], "--max-expansions?"),
    ],
)
def test_a_mistyped_option_is_answered_with_the_nearest(args: list[str], guess: str) -> None:
    result = runner.invoke(app, ["run", "--no-png", *args])
    assert result.exit_code == 2 and guess in result.stderr, result.output
