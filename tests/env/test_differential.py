"""The environment reproduces the thesis implementation's recorded traces and LLM runs exactly."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.env import EscGridEnv


def _traces(reference: Path) -> list[dict]:
    lines = (reference / "differential_traces.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def _cells(text: str) -> list[str]:
    return text.split("\n")


def _replay(trace: dict) -> str | None:
    """Replay one trace; return a description of the first difference, or None."""
    env = EscGridEnv(trace["level"], random_goal=False)
    env.reset(seed=0)
    changes: dict[int, list[tuple[int, int, str]]] = {}
    for step, x, y, letter in trace["grid_changes"]:
        changes.setdefault(step, []).append((x, y, letter))
    before = _cells(env.grid_text())
    terminated_at = None
    for i, expected_pose in enumerate(trace["agent"]):
        _, _, terminated, _, _ = env.step(int(trace["actions"][i]))
        after = _cells(env.grid_text())
        got = sorted(
            (x, y, after[y][x])
            for y in range(env.height)
            for x in range(env.width)
            if after[y][x] != before[y][x]
        )
        want = sorted(changes.get(i, []))
        pose = [*env.agent_pos, env.agent_dir]
        carrying = "1" if env.carrying is not None else "0"
        if got != want or pose != expected_pose or carrying != trace["carrying"][i]:
            return (
                f"level {trace['level']} step {i} action {trace['actions'][i]}: expected pose "
                f"{expected_pose} carrying {trace['carrying'][i]} changes {want}, got pose {pose} "
                f"carrying {carrying} changes {got}\ngrid now:\n{env.ascii()}"
            )
        before = after
        if terminated:
            terminated_at = i
            break
    if terminated_at != trace["terminated_at"]:
        return (
            f"level {trace['level']}: terminated at {terminated_at}, not {trace['terminated_at']}"
        )
    return None


def test_all_560_differential_traces_match(reference: Path) -> None:
    traces = _traces(reference)
    assert len(traces) == 560
    failures = [f"trace {n}: {msg}" for n, t in enumerate(traces) if (msg := _replay(t))]
    assert not failures, f"{len(failures)} of 560 traces differ; first:\n" + failures[0]


@pytest.mark.parametrize("runs_file", ["thesis_runs.json", "thesis_lvl5_runs.json"])
def test_recorded_llm_runs_reproduce_completion(reference: Path, runs_file: str) -> None:
    runs = json.loads((reference / runs_file).read_text())
    mismatches = []
    for i, run in enumerate(runs):
        env = EscGridEnv(run["lvl"])
        env.reset(seed=0)
        completed = False
        for action in run["solution"]:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated:
                completed = True
                break
            if truncated:
                break
        if completed != run["completed"]:
            mismatches.append((i, run["lvl"], run["completed"], completed))
    assert not mismatches, f"{len(mismatches)} runs differ (index, level, recorded, ours): " + str(
        mismatches[:5]
    )
