"""The trained planner ships with the package and runs on the embedded model.

The adapter under ``escagent/data/adapters/planner`` is the output of ``escagent train fit``
(see its model card); these tests check that it is there, that its GGUF file is exactly the
conversion of its peft weights, and that the embedded backend with it makes a valid choice on
lvl_1 through the real loop (valid: on the menu and parsed; whether it is a good choice is what
``benchmarks/trained_planner.py`` measures).
"""

from __future__ import annotations

from pathlib import Path

from escagent.agents import make_agent
from escagent.backends.adapters import CARD_FILE, GGUF_FILE, shipped_adapters
from escagent.backends.lora_gguf import convert_peft_to_gguf, read_config
from escagent.backends.packaged_model import default_model_path


def test_the_trained_planner_is_shipped_with_a_model_card() -> None:
    shipped = shipped_adapters()
    assert "planner" in shipped
    folder = shipped["planner"]
    assert (folder / CARD_FILE).is_file() and (folder / GGUF_FILE).is_file()
    _, spec = read_config(folder)
    assert spec.rank >= 1


def test_shipped_gguf_is_the_conversion_of_the_shipped_weights(tmp_path: Path) -> None:
    for name, folder in shipped_adapters().items():
        fresh = convert_peft_to_gguf(
            folder, tmp_path / f"{name}.gguf", base_gguf=default_model_path()
        )
        assert fresh.read_bytes() == (folder / GGUF_FILE).read_bytes(), name


def test_trained_planner_makes_a_valid_choice_on_lvl_1() -> None:
    agent = make_agent(
        "feedback",
        backend="llamacpp",
        backend_options={"adapter": "planner", "n_threads": 1},
        actions="choices",
        chunk=1,
        llm_calls=1,
        env_steps=300,
        max_tokens=96,
        retries=0,
    )
    record = agent.run("lvl_1", seed=0)
    call = record.turns[0].call
    assert call is not None and call.model.endswith("+lora:planner")
    assert call.error_kind is None, call.error
    assert isinstance(call.parsed["choice"], int)
    assert record.steps > 0  # the chosen option ran in the environment
