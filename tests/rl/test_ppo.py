"""The PPO baseline: training, the ``ppo`` agent, its sweep records, and the CLI (skips cleanly
without the optional extra ``rl``)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from escagent.cli import app

torch = pytest.importorskip("torch", reason="the optional extra 'rl' is not installed")
pytest.importorskip("stable_baselines3", reason="the optional extra 'rl' is not installed")

from escagent.agents import make_agent  # noqa: E402
from escagent.experiments import EpisodeStore, parse_config, run_sweep  # noqa: E402
from escagent.rl.train import file_sha256, policy_info, train_ppo  # noqa: E402
from escagent.rl.wrappers import make_env  # noqa: E402


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A policy after a few thousand steps: not trained, but a real saved PPO model."""
    path = tmp_path_factory.mktemp("ppo") / "tiny.zip"
    result = train_ppo(path, timesteps=1024, n_envs=2, max_steps=50)
    assert result.timesteps >= 1024 and Path(result.path) == path
    return path


def test_observation_is_the_full_grid_and_direction() -> None:
    env = make_env("lvl_1")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (22 * 22 * 3 + 4,) and obs.dtype.name == "float32"
    assert obs.min() >= 0.0 and obs.max() <= 1.0 and obs[-4:].tolist() == [1.0, 0.0, 0.0, 0.0]
    turned, *_ = env.step(1)
    assert turned[-4:].tolist() == [0.0, 1.0, 0.0, 0.0]


def test_saved_policy_has_a_sidecar(tiny_policy: Path) -> None:
    info = policy_info(tiny_policy)
    assert info["level"] == "lvl_1" and info["sha256"] == file_sha256(tiny_policy)
    assert info["max_steps"] == 50 and info["seconds"] >= 0


def test_ppo_agent_plays_reproducible_episodes(tiny_policy: Path) -> None:
    agent = make_agent("ppo", policy=str(tiny_policy), max_steps=40)
    first, again = agent.run("lvl_1", seed=3), agent.run("lvl_1", seed=3)
    assert first.agent == "ppo" and first.steps == len(first.actions) <= 40
    assert first.actions == again.actions
    assert first.turns[0].actions == first.actions and first.config["deterministic"] is False


def test_policy_checks(tiny_policy: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="escagent rl train"):
        make_agent("ppo", policy=str(tmp_path / "none.zip")).run("lvl_1", seed=0)
    with pytest.raises(ValueError, match="SHA-256 differs"):
        make_agent("ppo", policy=str(tiny_policy), policy_sha256="0" * 64).run("lvl_1", seed=0)


def test_ppo_episodes_go_into_sweep_records(tiny_policy: Path, tmp_path: Path) -> None:
    config = parse_config(
        {
            "name": "ppo-small",
            "levels": ["lvl_1", "lvl_5b"],
            "repeats": 2,
            "agents": [{"name": "ppo", "options": {"policy": str(tiny_policy), "max_steps": 30}}],
        }
    )
    result = run_sweep(config, tmp_path / "ppo.sqlite", workers=1)
    assert result.finished == 4 and result.failed == 0
    store = EpisodeStore(tmp_path / "ppo.sqlite", create=False)
    rows = list(store.episodes())
    store.close()
    assert {r["agent"] for r in rows} == {"ppo"} and {r["level"] for r in rows} == {
        "lvl_1",
        "lvl_5b",
    }
    assert all(r["llm_calls"] == 0 and r["steps"] <= 30 for r in rows)


def test_cli_train_and_eval(tmp_path: Path) -> None:
    runner = CliRunner()
    policy = tmp_path / "cli.zip"
    trained = runner.invoke(
        app,
        [
            "rl",
            "train",
            "--out",
            str(policy),
            "--timesteps",
            "1024",
            "--n-envs",
            "2",
            "--max-steps",
            "30",
        ],
    )
    assert trained.exit_code == 0, trained.output
    assert policy.is_file() and "escagent rl eval --policy" in trained.output
    db = tmp_path / "eval.sqlite"
    evaluated = runner.invoke(
        app,
        [
            "rl",
            "eval",
            "--policy",
            str(policy),
            "--out",
            str(db),
            "--episodes",
            "2",
            "--level",
            "lvl_1",
            "--level",
            "lvl_5c",
        ],
    )
    assert evaluated.exit_code == 0, evaluated.output
    assert "thesis PPO" in evaluated.output and "lvl_5c" in evaluated.output
    assert "19/100" in evaluated.output  # the thesis' lvl_5c PPO completion, beside ours
    missing = runner.invoke(app, ["rl", "eval", "--policy", str(tmp_path / "no.zip")])
    assert missing.exit_code == 2 and "escagent rl train" in missing.output


@pytest.mark.slow
def test_default_budget_learns_lvl_1_and_not_moved_goals(tmp_path: Path) -> None:
    """The thesis' pattern: trained on lvl_1 it walks the straight path, which also solves
    lvl_5 (key and door lie on it) and misses every goal that moved."""
    path = train_ppo(tmp_path / "ppo.zip").path
    agent = make_agent("ppo", policy=path, deterministic=True)
    assert agent.run("lvl_1", seed=0).completed
    assert agent.run("lvl_5", seed=0).completed
    assert not agent.run("lvl_5e", seed=0).completed
    assert not agent.run("lvl_11", seed=0).completed


def test_train_on_a_generated_distribution(tmp_path: Path) -> None:
    policy = tmp_path / "gen.zip"
    args = ["rl", "train", "--level", "generated:false_wall@8x8", "--out", str(policy)]
    args += ["--timesteps", "1024", "--n-envs", "2", "--max-steps", "30"]
    trained = CliRunner().invoke(app, args)
    assert trained.exit_code == 0, trained.output
    assert policy_info(policy)["level"] == "generated:false_wall@8x8"
    env = make_env(levels="generated:false_wall@8x8")
    assert env.reset(seed=0)[0].shape == (8 * 8 * 3 + 4,)
    bad = CliRunner().invoke(app, ["rl", "train", "--level", "generated:teleport@8x8"])
    assert bad.exit_code == 2 and "known:" in bad.output
