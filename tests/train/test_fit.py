"""``escagent train fit`` end to end at toy size on the real packaged model: real expert data, one
optimiser step, the adapter saved, a resumed run, the adapter reloaded with peft, one decision.
The held-out level is never trained on; the reply tokens alone carry the loss."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest

from escagent.backends.base import ChatMessage
from escagent.train.card import card_text
from escagent.train.data import collect
from escagent.train.decide import choose
from escagent.train.examples import FitError, encode
from escagent.train.fit import FitConfig, fit

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def toy_examples() -> list[Any]:
    """The shortest expert decision of each of two generated training levels."""
    _, examples = collect(
        mixes=("false_wall",), sizes=("8x8",), per_mix=2, seed=5, conditions=("gold",),
        histories=(1,),
    )  # fmt: skip
    shortest: dict[str, Any] = {}
    for example in sorted(examples, key=lambda e: len(e.messages[-1]["content"])):
        shortest.setdefault(example.level, example)
    assert len(shortest) == 2
    return list(shortest.values())


CONFIG = FitConfig(
    steps=1, batch=1, top_layers=1, eval_examples=1, checkpoint_every=1, heldout=0.5,
    max_tokens=4000, threads=1, choice_weight=4.0, balance=1.0, conditions=("gold",),
)  # fmt: skip


@pytest.fixture(scope="module")
def toy_run(toy_examples, gemma_base, tmp_path_factory) -> tuple[Path, Any]:
    model, tokenizer = gemma_base
    out = tmp_path_factory.mktemp("fit")
    return out, fit(toy_examples, out, CONFIG, model=model, tokenizer=tokenizer)


def test_one_step_writes_a_peft_adapter_and_metrics(toy_run) -> None:
    out, metrics = toy_run
    config = json.loads((out / "adapter" / "adapter_config.json").read_text())
    assert config["r"] == 8 and config["layers_to_transform"] == [17]
    assert set(config["target_modules"]) == {
        "q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"
    }  # fmt: skip
    assert "gguf" in config["base_model_name_or_path"]
    assert (out / "adapter" / "adapter_model.safetensors").stat().st_size > 10_000
    assert metrics.steps == 1 and metrics.train_examples == 1 and metrics.heldout_examples == 1
    assert math.isfinite(metrics.heldout_loss_before) and math.isfinite(metrics.heldout_loss_after)
    assert metrics.heldout_loss_after != metrics.heldout_loss_before  # the step changed the model
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["steps"] == 1 and saved["config"]["choice_weight"] == 4.0
    assert set(metrics.heldout_baselines) >= {"always_1", "uniform_random", "heldout_majority"}
    assert metrics.heldout_picks_one_after in (0.0, 1.0)  # one held-out decision
    assert metrics.heldout_choice_accuracy_after in (0.0, 1.0)
    assert metrics.heldout_baselines["advice_named"] == 0  # the gold condition has no advice
    gold = metrics.heldout_by_condition["gold"]
    assert gold["decisions"] == 1
    assert gold["choice_accuracy_after"] == metrics.heldout_choice_accuracy_after
    seen = metrics.train_sample  # the one training decision, scored after the step
    assert seen["decisions"] == 1 and seen["choice_accuracy"] in (0.0, 1.0)
    assert math.isfinite(seen["loss"]) and seen["always_1"] in (0.0, 1.0)
    assert saved["train_sample"] == seen


def test_encoded_discovery_decisions_know_the_advised_option(gemma_base) -> None:
    _, tokenizer = gemma_base
    _, examples = collect(
        mixes=("false_wall",), sizes=("8x8",), per_mix=1, seed=5, conditions=("discovered",),
        histories=(1,),
    )  # fmt: skip
    encoded = [encode(e, tokenizer) for e in examples]
    assert encoded and all(e.condition == "discovered" for e in encoded)
    named = [e for e in encoded if e.advised is not None]
    assert named, "the discovery prompts carry a [Safe experiment] section naming an option"
    for example, item in zip(examples, encoded, strict=True):
        text = example.messages[-1]["content"]
        assert (f"Menu option {item.advised} " in text) == (item.advised is not None)


def test_only_reply_tokens_are_targets(toy_examples, gemma_base) -> None:
    _, tokenizer = gemma_base
    item = encode(toy_examples[0], tokenizer)
    assert item.prompt[0] == tokenizer.bos_token_id
    assert tokenizer.decode(item.reply).startswith('{"choice": ')
    assert tokenizer.decode(item.reply[-1:]) == "<end_of_turn>"
    assert tokenizer.decode(item.reply[item.choice_at : item.choice_at + 1]) == str(item.choice)[0]


def test_a_run_resumes_from_its_checkpoint(toy_run, toy_examples, gemma_base) -> None:
    out, first = toy_run
    model, tokenizer = gemma_base
    other = CONFIG.model_copy(update={"lr": 1e-3})
    with pytest.raises(FitError, match="other data or settings"):
        fit(toy_examples, out, other, model=model, tokenizer=tokenizer)
    seen: list[int] = []
    resumed = fit(
        toy_examples, out, CONFIG.model_copy(update={"steps": 2}), model=model,
        tokenizer=tokenizer, progress=lambda step, total, loss: seen.append(step),
    )  # fmt: skip
    assert seen == [2] and resumed.steps == 2  # step 1 came from the checkpoint
    assert resumed.log[0] == first.log[0] and len(resumed.log) == 2
    assert resumed.heldout_loss_before == first.heldout_loss_before


def test_a_run_starts_from_another_runs_adapter(
    toy_run, toy_examples, gemma_base, tmp_path
) -> None:
    out, _ = toy_run
    model, tokenizer = gemma_base
    start = tmp_path / "start"
    shutil.copytree(out / "adapter", start)  # as it is now (another test may resume the run)
    ended = json.loads((out / "metrics.json").read_text())["heldout_loss_after"]
    warm = CONFIG.model_copy(update={"init_from": str(start)})
    metrics = fit(toy_examples, tmp_path / "warm", warm, model=model, tokenizer=tokenizer)
    # evaluated before its first step, the warm run is where the other run ended
    assert metrics.heldout_loss_before == pytest.approx(ended, rel=1e-4)
    assert metrics.config["init_from"] == str(start)
    # the starting adapter's folder holds no records: the model card says so
    assert metrics.started_from == {"adapter": str(start.resolve())}
    shutil.copy(out / "metrics.json", tmp_path / "metrics.json")  # now start/.. is a run folder
    chained = fit(toy_examples, tmp_path / "chained", warm, model=model, tokenizer=tokenizer)
    assert chained.started_from is not None and chained.started_from["steps"] >= 1
    assert chained.started_from["config"]["choice_weight"] == 4.0
    card = card_text(chained.model_dump(mode="json"))
    assert "warm-started from another run's adapter" in card
    assert f"started from `{start.resolve()}`, trained for" in card
    with pytest.raises(FitError, match="same --rank"):
        fit(toy_examples, tmp_path / "r4", warm.model_copy(update={"rank": 4}), model=model,
            tokenizer=tokenizer)  # fmt: skip
    with pytest.raises(FitError, match="no peft adapter there"):
        fit(toy_examples, tmp_path / "none", CONFIG.model_copy(update={"init_from": str(tmp_path)}),
            model=model, tokenizer=tokenizer)  # fmt: skip


def test_the_reloaded_adapter_makes_a_valid_choice(toy_run, toy_examples, gemma_base) -> None:
    from peft import PeftModel
    from safetensors.torch import load_file

    out, _ = toy_run
    model, tokenizer = gemma_base
    tuned = PeftModel.from_pretrained(model, str(out / "adapter"))
    try:
        saved = load_file(str(out / "adapter" / "adapter_model.safetensors"))
        loaded = {k: v for k, v in tuned.state_dict().items() if "lora_" in k}
        assert len(loaded) == len(saved) == 14  # A and B of 7 projections in one layer
        example = toy_examples[0]
        messages = [ChatMessage.model_validate(m) for m in example.messages]
        number = choose(tuned, tokenizer, messages, example.options)
        assert 1 <= number <= example.options
    finally:
        tuned.unload()


def test_ship_copies_the_adapter_with_a_model_card(toy_run, tmp_path: Path) -> None:
    from escagent.train.card import ship

    out, metrics = toy_run
    folder = ship(out, tmp_path / "planner")
    for name in ("adapter_config.json", "adapter_model.safetensors"):
        assert (folder / name).read_bytes() == (out / "adapter" / name).read_bytes()
    card = (folder / "README.md").read_text()
    assert "never trained on" in card and "train-split" in card
    assert all(level in card for level in metrics.heldout_levels)
    seen = metrics.train_sample
    accuracy = f"choice accuracy {seen['choice_accuracy']:.2f}"
    assert f"On 1 of its own training decisions after training: {accuracy}" in card
    with pytest.raises(FileNotFoundError, match=r"metrics\.json"):
        ship(tmp_path / "nothing", tmp_path / "x")


def test_the_card_names_the_loss_the_grouping_and_the_advice_baseline(toy_run) -> None:
    _, metrics = toy_run
    data = metrics.model_dump(mode="json")
    plain = card_text(data)
    assert "grouped by length" in plain and "loss on the reply tokens only" in plain
    assert "--input-scaled" not in plain and "[Safe experiment]" not in plain  # gold: no advice
    data["config"].update(grouping="mixed", loss="choice", input_scaled=True)
    data["heldout_baselines"].update(advice_named=0.5, follow_advice=0.75)
    card = card_text(data)
    assert "a fresh shuffle each epoch" in card and "and the one ending it only" in card
    assert "(`--input-scaled`)" in card
    assert "copying the option it names (named on 50% of them) 0.75" in card
    assert "noise injection" not in card
    data["data"].update(noise=0.2, noised_turns=31)
    assert "with probability 0.2 (31 of the kept decisions)" in card_text(data)


SHIPPED = Path(__file__).resolve().parents[2] / "escagent" / "data" / "adapters" / "planner"


def test_the_shipped_adapter_loads_and_makes_a_valid_choice_on_lvl_1(gemma_base) -> None:
    """The packaged adapter (``escagent/data/adapters/planner``) on the first planner turn of
    lvl_1 under the choices interface (the prompt the discovery agent sends)."""
    import re

    from peft import PeftModel

    from escagent.agents import make_agent
    from escagent.backends import ScriptedBackend

    model, tokenizer = gemma_base
    backend = ScriptedBackend([{"choice": 1, "reasoning": ""}])
    agent = make_agent(
        "discovery", actions="choices", chunk=1, history=2, backend=backend, llm_calls=1
    )
    agent.run("lvl_1", seed=0)
    messages = backend.calls[0].messages
    found = re.search(r"Choose by number \(1 to (\d+)\)", messages[-1].content)
    assert found is not None
    count = int(found.group(1))
    card = (SHIPPED / "README.md").read_text()
    assert "never trained on" in card
    tuned = PeftModel.from_pretrained(model, str(SHIPPED))
    try:
        assert 1 <= choose(tuned, tokenizer, messages, count) <= count
    finally:
        tuned.unload()


def test_an_input_scaled_run_on_mixed_batches_resumes_where_it_stopped(
    toy_examples, gemma_base, tmp_path
) -> None:
    """``--input-scaled --grouping mixed`` on the real model: the factors change the steps, and a
    run stopped after one step and resumed measures the same factors (on the base model) and
    ends where an uninterrupted run does."""
    import torch
    from safetensors.torch import load_file

    model, tokenizer = gemma_base
    scaled = CONFIG.model_copy(update={"input_scaled": True, "grouping": "mixed", "steps": 2})
    whole = fit(toy_examples, tmp_path / "whole", scaled, model=model, tokenizer=tokenizer)
    assert whole.config["input_scaled"] and whole.config["grouping"] == "mixed"
    assert math.isfinite(whole.heldout_loss_after)
    cut = tmp_path / "cut"
    fit(toy_examples, cut, scaled.model_copy(update={"steps": 1}), model=model, tokenizer=tokenizer)
    fit(toy_examples, cut, scaled, model=model, tokenizer=tokenizer)  # resumes at step 1
    plain = scaled.model_copy(update={"input_scaled": False})
    fit(toy_examples, tmp_path / "plain", plain, model=model, tokenizer=tokenizer)

    def weights(run: str) -> dict[str, Any]:
        return load_file(tmp_path / run / "adapter" / "adapter_model.safetensors")

    a_whole, a_cut, a_plain = weights("whole"), weights("cut"), weights("plain")
    for key in a_whole:
        assert torch.allclose(a_whole[key], a_cut[key], atol=1e-6), key
    moved = [k for k in a_whole if "lora_A" in k and not torch.equal(a_whole[k], a_plain[k])]
    assert len(moved) == 7  # every projection's A took the scaled steps
