"""``escagent train data``: expert decisions through the real loop, on training levels only.

Every example must be the exact prompt the loop sends (rebuilt here from the level by replaying
the reply texts through a scripted backend), its reply must be one the planner accepts and pick a
listed option, and no example may come from a thesis layout or a shipped test-set layout: that is
checked on the layouts themselves (signatures of the recorded level texts), not on names.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from escagent.levels import parse_level
from escagent.levels.generate import signature, split_of, thesis_signatures
from escagent.levels.load import load_level
from typer.testing import CliRunner

from escagent.backends import ScriptedBackend
from escagent.backends.base import ChatMessage
from escagent.backends.chat_text import gemma_prompt
from escagent.cli import app
from escagent.planning.menu_moves import option_for
from escagent.train.data import (
    DataError,
    check_levels,
    collect,
    held_out_signatures,
    parse_condition,
    play,
    read_data,
    training_levels,
    write_data,
)
from escagent.train.teacher import reply_text

MIXES = ("false_wall", "keycrate_creation,keycrate_duplication")  # two levels each


@pytest.fixture(scope="module")
def small() -> tuple:
    return collect(mixes=MIXES, sizes=("8x8",), per_mix=2, seed=5, histories=(1, 2))


def test_examples_come_from_training_layouts_only(small) -> None:
    manifest, examples = small
    assert len({level.name for level in manifest.levels}) == len(manifest.levels)
    assert examples and manifest.kept_episodes > 0
    forbidden = thesis_signatures() | set(held_out_signatures())
    recorded = {}
    for level in manifest.levels:
        parsed = parse_level(level.text, source=level.name)
        assert signature(parsed.grid) == level.signature  # the recorded signature is the layout's
        assert split_of(parsed.grid) == "train"
        assert level.signature not in forbidden
        recorded[level.name] = level.signature
    for example in examples:
        assert recorded[example.level] == example.signature
        assert example.signature not in forbidden


def test_the_check_refuses_thesis_and_test_layouts() -> None:
    with pytest.raises(DataError, match="thesis layout"):
        check_levels([load_level("lvl_3")])
    with pytest.raises(DataError, match="test level generated:test-false_wall/004"):
        check_levels([load_level("generated:test-false_wall/004")])


def test_replies_pick_a_listed_option_and_parse(small) -> None:
    _, examples = small
    for example in examples:
        reply = json.loads(example.reply)
        assert list(reply) == ["choice", "reasoning"] and reply["choice"] == example.choice
        assert 1 <= example.choice <= example.options
        user = example.messages[-1]["content"]
        assert f"Choose by number (1 to {example.options})" in user
        assert f"\n{example.choice}) " in user
    conditions = {e.condition for e in examples}
    assert {"none", "gold", "discovered"} <= conditions, conditions


def test_prompts_are_what_the_loop_sends(small) -> None:
    """Replaying an episode's replies through the scripted backend sends the same messages."""
    from escagent.agents import make_agent

    manifest, examples = small
    first = examples[0]
    episode = [
        e
        for e in examples
        if (e.level, e.condition, e.seed) == (first.level, first.condition, first.seed)
    ]
    level = next(
        parse_level(lv.text, source=lv.name) for lv in manifest.levels if lv.name == first.level
    )
    backend = ScriptedBackend([e.reply for e in episode])
    _, cond = parse_condition(first.condition)
    options = {"nlwm": cond.nlwm} if cond.nlwm else {}
    agent = make_agent(
        cond.agent, actions="choices", chunk=1, history=first.history, backend=backend,
        llm_calls=60, env_steps=600, retries=0, timeout_s=None, **options,
    )  # fmt: skip
    record = agent.run(level, seed=first.seed)
    assert record.completed
    sent = [[m.model_dump() for m in call.messages] for call in backend.calls]
    assert sent == [e.messages for e in episode]


def test_the_reply_matches_the_embedded_grammar_and_prompt_format() -> None:
    """llama.cpp's grammar (sorted schema keys) writes "choice" first, then the optional keys;
    the prompt text is llama-cpp's own gemma format."""
    from typing import Literal

    from llama_cpp import llama_chat_format, llama_grammar

    from escagent.backends.llamacpp import LlamaCppBackend, fold_system
    from escagent.planner import reply_model

    schema = LlamaCppBackend()._model_schema(reply_model(Literal[(1, 2, 3)], 1, "choice"))
    root = next(
        line
        for line in llama_grammar.json_schema_to_gbnf(
            json.dumps(schema, sort_keys=True)
        ).splitlines()
        if line.startswith("root ::=")
    )
    assert root.index("choice-kv") < root.index("reasoning-kv")
    assert reply_text(2, "why").startswith('{"choice": 2, "reasoning": ')
    messages = [ChatMessage(role="system", content="S"), ChatMessage(role="user", content="U")]
    formatted = llama_chat_format.format_gemma(messages=fold_system(messages))
    assert gemma_prompt(messages) == formatted.prompt


def test_dropped_episodes_are_counted_with_their_reason() -> None:
    # a level the explorer expert cannot finish from an empty memory (seed 3's it solves since
    # the crate guard of planning/spoil.py)
    level = training_levels(["crate_button"], ["10x10"], 1, 5)[0]
    examples, why = play(level, "none", 2, 0, llm_calls=60, env_steps=600)
    assert examples == [] and why.startswith("expert stuck")
    examples, why = play(level, "gold", 2, 0, llm_calls=60, env_steps=600)
    assert examples and why == ""
    _, why = play(level, "gold", 2, 0, llm_calls=1, env_steps=600)
    assert why == "goal not reached"


def test_file_round_trip_and_truncation(small, tmp_path: Path) -> None:
    manifest, examples = small
    path = tmp_path / "data.jsonl"
    write_data(path, manifest, examples)
    again, read = read_data(path)
    assert again == manifest and read == examples
    path.write_text("\n".join(path.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(DataError, match="truncated"):
        read_data(path)
    with pytest.raises(DataError, match="escagent train data"):
        read_data(tmp_path / "missing.jsonl")


def test_unknown_conditions_are_refused() -> None:
    with pytest.raises(DataError, match="unknown condition"):
        parse_condition("golden")
    with pytest.raises(DataError, match="unknown expert"):
        parse_condition("none:sage")


def test_the_cli_writes_data(tmp_path: Path) -> None:
    out = tmp_path / "d.jsonl"
    args = ["train", "data", "-o", str(out), "--mechanics", "false_wall", "--sizes", "8x8"]
    result = CliRunner().invoke(app, [*args, "--per-mix", "1", "--conditions", "gold"])
    assert result.exit_code == 0, result.output
    manifest, examples = read_data(out)
    assert manifest.command.startswith("escagent") and manifest.conditions == {"gold": "oracle"}
    assert json.loads(result.output[result.output.index("{") :])["examples"] == len(examples)
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 2 and "--force" in again.output
    noisy = CliRunner().invoke(app, [*args, "--per-mix", "1", "--noise", "0.3", "--force"])
    assert noisy.exit_code == 0, noisy.output
    assert read_data(out)[0].noise == 0.3 and '"noise": 0.3' in noisy.output


def test_option_for_finds_the_goal_option() -> None:
    from escagent.env import make

    from escagent.planning.believed import Move
    from escagent.planning.choices import ChoicesInterface
    from escagent.planning.colour_beliefs import BelievedWorld
    from escagent.reporting.state import snapshot

    env = make("lvl_1")
    env.reset(seed=0)
    menu = ChoicesInterface().offer(env, BelievedWorld(), "colours").menu
    assert menu is not None
    snap = snapshot(env)
    goal = next(p for p, k in snap.cells.items() if k == "goal")
    assert any(o.kind == "goal" for o in menu.options), menu.lines()
    w = env.width
    move = Move(goal[1] * w + goal[0], 0, goal[1] * w + goal[0] - 1)
    number = option_for(menu, snap, move)
    assert number is not None and menu.options[number - 1].kind == "goal"


def test_noise_runs_other_options_and_records_the_experts() -> None:
    """With ``noise`` some turns run a random other option; each example still carries the
    expert's reply, and replaying what ran reproduces every prompt (the history shows the
    option that ran); the same seed gives the same data."""
    from escagent.agents import make_agent
    from escagent.train.teacher import NOISE_REASONING

    level = training_levels(["key_keydoor"], ["8x8"], 1, 7)[0]
    examples, why = play(level, "discovered", 2, 3, llm_calls=60, env_steps=600, noise=0.4)
    assert examples and why == "", why
    noised = [e for e in examples if e.ran is not None]
    assert noised and len(noised) < len(examples)
    for e in noised:
        assert e.ran != e.choice and 1 <= e.ran <= e.options
        assert json.loads(e.reply)["choice"] == e.choice  # the label is the expert's
    ran = [reply_text(e.ran, NOISE_REASONING) if e.ran else e.reply for e in examples]
    backend = ScriptedBackend(ran)
    agent = make_agent(
        "discovery", actions="choices", chunk=1, history=2, backend=backend, llm_calls=60,
        env_steps=600, retries=0, timeout_s=None, memory_db=":memory:",
    )  # fmt: skip
    assert agent.run(level, seed=3).completed
    assert [[m.model_dump() for m in c.messages] for c in backend.calls] == [
        e.messages for e in examples
    ]
    after = examples[examples.index(noised[0]) + 1].messages[-1]["content"]
    assert f"you asked for [{noised[0].ran}) " in after
    again, _ = play(level, "discovered", 2, 3, llm_calls=60, env_steps=600, noise=0.4)
    assert again == examples
    with pytest.raises(DataError, match="noise"):
        collect(mixes=("false_wall",), sizes=("8x8",), per_mix=1, noise=1.0)
