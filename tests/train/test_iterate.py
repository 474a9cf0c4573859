"""``escagent train iterate`` at toy size on the real packaged model: one round from the shipped
adapter on one fresh training level (one sampled decision on the embedded backend, labelled by
the oracle), one optimiser step on the base data plus that round's examples, then the new adapter
reloaded on the embedded backend makes one valid menu choice."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from escagent.levels.generate import signature, thesis_signatures

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend
from escagent.train.data import collect, held_out_signatures, read_data
from escagent.train.fit import FitConfig
from escagent.train.iterate import LEARNER, iterate, learner_episode, round_levels
from escagent.train.teacher import reply_text

pytestmark = pytest.mark.slow

CONFIG = FitConfig(
    steps=1, batch=1, top_layers=1, heldout=0.0, eval_examples=0, checkpoint_every=1,
    max_tokens=4000, threads=1,
)  # fmt: skip


@pytest.fixture(scope="module")
def base() -> tuple[Any, list[Any]]:
    manifest, examples = collect(
        mixes=("false_wall",), sizes=("8x8",), per_mix=1, seed=5, conditions=("gold",),
        histories=(1,),
    )  # fmt: skip
    shortest = min(examples, key=lambda e: len(e.messages[-1]["content"]))
    return manifest.model_copy(update={"examples": 1}), [shortest]


def test_one_round_plays_labels_retrains_and_the_new_adapter_decides(
    base, gemma_base, tmp_path: Path
) -> None:
    model, tokenizer = gemma_base
    reports = iterate(
        base, tmp_path, adapter="planner", rounds=1, fit_config=CONFIG, model=model,
        tokenizer=tokenizer, mixes=("false_wall",), sizes=("8x8",), per_mix=1,
        conditions=("gold",), histories=(1,), temperature=0.7, llm_calls=1, env_steps=60,
        n_threads=1,
    )  # fmt: skip
    (report,) = reports
    assert report.episodes == 1 and report.levels == 1 and report.adapter == "planner"
    assert report.own_examples + report.corrections == 1  # its one decision, kept either way
    assert report.train_examples == 2  # the base example and the round's
    assert json.loads((tmp_path / "rounds.json").read_text())[0]["round"] == 0
    manifest, examples = read_data(tmp_path / "round-0" / "data.jsonl")
    (level,) = manifest.levels
    assert level.signature not in {lv.signature for lv in base[0].levels}  # a fresh level
    assert level.signature not in thesis_signatures() | set(held_out_signatures())
    assert examples[0].signature == level.signature
    assert examples[0].expert == (LEARNER if report.completed else "oracle")
    adapter = Path(report.fit_run) / "adapter"
    record = make_agent(
        "feedback", backend="llamacpp", backend_options={"adapter": str(adapter), "n_threads": 1},
        actions="choices", chunk=1, llm_calls=1, env_steps=60, max_tokens=96, retries=0,
    ).run("lvl_1", seed=0)  # fmt: skip
    call = record.turns[0].call
    assert call is not None and call.error_kind is None, call.error
    assert isinstance(call.parsed["choice"], int) and record.steps > 0


def test_round_levels_are_fresh_training_levels(base) -> None:
    manifest, _ = base
    seen = {lv.signature for lv in manifest.levels}
    levels = round_levels(("false_wall",), ("8x8",), 2, 5, seen)
    assert len(levels) == 1  # seed 5's first level was trained on: only the second is fresh
    assert signature(levels[0].grid) not in seen


def test_a_learner_episode_keeps_its_own_success_or_the_experts_corrections() -> None:
    """One decision on a fresh level whose menu lists the goal first: answering 1 solves it and
    the learner's own reply is kept (in the grammar's text form); answering 2 does not, and the
    turn comes back relabelled with the oracle's pick (1) in the learner's own situation."""
    level = round_levels(("false_wall",), ("8x8",), 1, 6, set())[0]

    def play(number: int) -> tuple[Any, ScriptedBackend]:
        learner = ScriptedBackend([{"reasoning": "mine", "choice": number}] * 2)
        episode = learner_episode(
            level, "gold", 1, 0, learner, temperature=0.0, llm_calls=1, env_steps=60
        )
        return episode, learner

    solved, _ = play(1)
    assert solved.completed and not solved.corrections
    (own,) = solved.own
    assert own.expert == LEARNER and own.reply == reply_text(1, "mine")
    failed, learner = play(2)
    assert not failed.completed and not failed.own
    (fix,) = failed.corrections
    assert fix.expert == "oracle" and fix.choice == 1 and fix.options >= 2
    assert fix.reply.startswith('{"choice": 1, "reasoning": ')
    assert learner.calls[0].messages[-1].content == fix.messages[-1]["content"]


def test_the_cli_refuses_bad_settings_clearly(base, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from escagent.cli import app
    from escagent.train.data import write_data

    data = tmp_path / "base.jsonl"
    write_data(data, *base)
    settings = tmp_path / "settings.json"
    settings.write_text(json.dumps({"config": {"balance": 3}}))
    result = CliRunner().invoke(
        app, ["train", "iterate", "--data", str(data), "--out", str(tmp_path / "it"),
              "--fit-settings", str(settings)],
    )  # fmt: skip
    assert result.exit_code == 2 and "bad --fit-settings" in result.output
    assert "balance" in result.output and not (tmp_path / "it").exists()
