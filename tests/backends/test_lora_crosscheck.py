"""The GGUF LoRA conversion is right: llama.cpp running the converted adapter on the q4 base moves
the next-token logits the way transformers + peft move them on the float32 base.

One load of the packaged Gemma 3 270M in transformers (2-3 minutes here) is shared by every test
of the session (the ``gemma_base`` fixture of ``tests/conftest.py``). The adapter is a random
test adapter (non-zero lora_B) made with peft in ``tmp_path``; never a trained model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import peft  # the train extra (scripts/check.sh installs it: no skip)
import pytest
import torch

from escagent.backends import ChatMessage
from escagent.backends.chat_text import gemma_prompt
from escagent.backends.hf_models import fresh_copy, load_base
from escagent.backends.llamacpp import default_model_path
from escagent.backends.lora_gguf import MODULE_TO_GGUF, convert_peft_to_gguf

PROMPTS = [
    "The capital of France is",
    "Once upon a time",
    "def fibonacci(n):",
    gemma_prompt([ChatMessage(role="user", content="Pick 1) walk to green or 2) push orange.")]),
]


@pytest.fixture(scope="module")
def hf(gemma_base: tuple[Any, Any]) -> Any:
    return load_base()  # the session's one load (gemma_base registers it)


@pytest.fixture(scope="module")
def adapted(hf: Any, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """A peft model with a random adapter on all seven projections, and its saved directory."""
    config = peft.LoraConfig(
        r=8, lora_alpha=16, lora_dropout=0.0, target_modules=list(MODULE_TO_GGUF)
    )
    torch.manual_seed(0)
    model = peft.get_peft_model(fresh_copy(hf), config)
    with torch.no_grad():
        for name, param in model.named_parameters():
            if "lora_B" in name:
                param.normal_(0.0, 0.02)
    model.eval()
    folder = tmp_path_factory.mktemp("adapter")
    model.save_pretrained(str(folder))
    return model, folder


def _llama_logits(lora: Path | None) -> list[tuple[list[int], np.ndarray]]:
    from llama_cpp import Llama

    extra = {"lora_path": str(lora)} if lora else {}
    llama = Llama(
        model_path=str(default_model_path()),
        n_ctx=256,
        n_threads=1,
        logits_all=True,
        verbose=False,
        **extra,
    )
    try:
        out = []
        for text in PROMPTS:
            tokens = llama.tokenize(text.encode(), add_bos=True, special=True)
            llama.reset()
            llama.eval(tokens)
            out.append((tokens, np.array(llama.scores[len(tokens) - 1])))
        return out
    finally:
        llama.close()


def test_converted_adapter_moves_llama_cpp_logits_like_peft(
    adapted: tuple[Any, Path], hf: Any, tmp_path: Path
) -> None:
    model, folder = adapted
    gguf = convert_peft_to_gguf(folder, tmp_path / "adapter.gguf", base_gguf=default_model_path())
    plain, with_lora = _llama_logits(None), _llama_logits(gguf)
    changed_top = 0
    for (tokens, base_ll), (_, lora_ll) in zip(plain, with_lora, strict=True):
        # the same ids go to both models; the tokenizers agree on them too
        assert list(hf.tokenizer(PROMPTS[plain.index((tokens, base_ll))]).input_ids) == tokens
        ids = torch.tensor([tokens])
        with torch.inference_mode():
            with model.disable_adapter():
                base_hf = model(input_ids=ids).logits[0, -1].float().numpy()
            lora_hf = model(input_ids=ids).logits[0, -1].float().numpy()
        delta_ll, delta_hf = lora_ll - base_ll, lora_hf - base_hf
        # q4 vs float32 bases differ by about a logit; the adapter moves logits by several
        assert np.abs(delta_hf).max() > 2.0
        assert np.corrcoef(delta_ll, delta_hf)[0, 1] > 0.9
        assert int(lora_ll.argmax()) == int(lora_hf.argmax())
        changed_top += int(base_hf.argmax() != lora_hf.argmax())
    assert changed_top >= 1  # the comparison includes a prompt where the adapter changed the pick


def test_zero_adapter_is_the_base_model(hf: Any) -> None:
    config = peft.LoraConfig(r=4, lora_alpha=8, target_modules=["q_proj", "v_proj"])
    model = peft.get_peft_model(fresh_copy(hf), config)  # lora_B starts at zero
    ids = torch.tensor([hf.tokenizer(PROMPTS[0]).input_ids])
    with torch.inference_mode():
        plain = hf.model(input_ids=ids).logits
        np.testing.assert_allclose(model(input_ids=ids).logits.numpy(), plain.numpy(), atol=1e-5)


def test_transformers_backend_runs_base_and_adapter(adapted: tuple[Any, Path]) -> None:
    from pydantic import BaseModel

    from escagent.backends import CallOptions, make_backend

    class Reply(BaseModel):
        choice: int

    _, folder = adapted
    messages = [ChatMessage(role="user", content='Reply with JSON {"choice": 1}.')]
    options = CallOptions(max_tokens=6, retries=0)
    for adapter in (None, str(folder)):
        backend = make_backend("transformers", adapter=adapter, n_threads=1)
        reply = backend.complete(messages, Reply, options)
        record = reply.record
        assert record.backend == "transformers" and record.input_tokens > 10
        assert 1 <= record.output_tokens <= 6
        # free decoding: either a valid reply or a reply error kind, never a crash
        assert reply.ok or record.error_kind in {"invalid_json", "schema", "truncated", "empty"}
        assert backend._identity()["constrained"] is False
    assert backend.model.endswith(f"+lora:{folder.name}")
