"""Converting a peft LoRA adapter to llama.cpp's GGUF LoRA, and running it in the embedded backend.

The adapters here are random or zero test adapters built on the real base model's shapes (see
``lora_helpers``); the cross-check against transformers + peft is in ``test_lora_crosscheck``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from gguf import GGUFReader

from escagent.backends import BackendUnavailable, CallOptions, ChatMessage, adapters, llamacpp
from escagent.backends.llamacpp import LlamaCppBackend, default_model_path
from escagent.backends.lora_gguf import (
    AdapterError,
    base_shapes,
    convert_peft_to_gguf,
    gguf_tensors,
    read_safetensors,
)
from tests.backends.lora_helpers import make_adapter, write_safetensors


@pytest.fixture(scope="module")
def base() -> Path:
    return default_model_path()


def test_conversion_writes_llama_cpp_lora_conventions(tmp_path: Path, base: Path) -> None:
    folder = make_adapter(tmp_path / "ad", base, rank=4, alpha=8, layers=range(2))
    out = convert_peft_to_gguf(folder, tmp_path / "ad.gguf", base_gguf=base)
    reader = GGUFReader(str(out))
    meta = {k: reader.fields[k].contents() for k in reader.fields if not k.startswith("GGUF.")}
    assert meta["general.type"] == "adapter" and meta["adapter.type"] == "lora"
    assert meta["general.architecture"] == "gemma3" and meta["adapter.lora.alpha"] == 8.0
    shapes = {t.name: [int(n) for n in t.shape] for t in reader.tensors}
    # GGUF dimension order: lora_a ne = [in, r], lora_b ne = [r, out]; base attn_q is 640 -> 1024
    assert shapes["blk.0.attn_q.weight.lora_a"] == [640, 4]
    assert shapes["blk.0.attn_q.weight.lora_b"] == [4, 1024]
    assert shapes["blk.1.ffn_down.weight.lora_a"] == [2048, 4]
    assert shapes["blk.1.ffn_down.weight.lora_b"] == [4, 640]
    assert len(shapes) == 2 * 2 * 2
    # the header reader that checks shapes against a base agrees with gguf's own reader
    assert base_shapes(out) == ("gemma3", {k: tuple(reversed(v)) for k, v in shapes.items()})
    _, tensors = gguf_tensors(folder)
    written = {t.name: np.asarray(t.data) for t in reader.tensors}
    for name, array in tensors.items():
        np.testing.assert_array_equal(written[name], array)


def test_rslora_alpha_is_folded_so_llama_cpp_scales_like_peft(tmp_path: Path, base: Path) -> None:
    folder = make_adapter(
        tmp_path / "rs", base, rank=16, alpha=8, layers=range(1), config={"use_rslora": True}
    )
    out = convert_peft_to_gguf(folder, tmp_path / "rs.gguf")
    alpha = GGUFReader(str(out)).fields["adapter.lora.alpha"].contents()
    # llama.cpp applies alpha / r; rank-stabilised peft applies alpha / sqrt(r)
    assert alpha / 16 == pytest.approx(8 / math.sqrt(16))


def test_bf16_and_f16_weights_read_as_float32(tmp_path: Path) -> None:
    values = np.array([[1.0, -2.5], [0.15625, 3.0]], dtype=np.float32)
    for dtype in ("BF16", "F16"):
        write_safetensors(tmp_path / f"{dtype}.safetensors", {"x": values}, dtype)
        read = read_safetensors(tmp_path / f"{dtype}.safetensors")["x"]
        assert read.dtype == np.float32
        np.testing.assert_array_equal(read, values)


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"use_dora": True}, "DoRA"),
        ({"rank_pattern": {"q_proj": 8}}, "per-module ranks"),
        ({"bias": "all"}, "holds no biases"),
        ({"modules_to_save": ["lm_head"]}, "fully trained modules"),
        ({"peft_type": "IA3"}, "only LORA converts"),
    ],
)
def test_unconvertible_adapters_are_refused_with_the_reason(
    tmp_path: Path, base: Path, config: dict[str, object], message: str
) -> None:
    folder = make_adapter(tmp_path / "bad", base, layers=range(1), config=config)
    with pytest.raises(AdapterError, match=message):
        convert_peft_to_gguf(folder, tmp_path / "bad.gguf")
    assert not (tmp_path / "bad.gguf").exists()


def test_foreign_tensors_and_shapes_are_refused(tmp_path: Path, base: Path) -> None:
    folder = make_adapter(tmp_path / "emb", base, layers=range(1))
    write_safetensors(
        folder / "adapter_model.safetensors",
        {"base_model.model.model.embed_tokens.lora_embedding_A": np.zeros((4, 8))},
    )
    with pytest.raises(AdapterError, match="not a LoRA A/B matrix"):
        convert_peft_to_gguf(folder, tmp_path / "emb.gguf")
    half = make_adapter(tmp_path / "half", base, layers=range(1), modules=("q_proj",))
    tensors = read_safetensors(half / "adapter_model.safetensors")
    del tensors["base_model.model.model.layers.0.self_attn.q_proj.lora_B.weight"]
    write_safetensors(half / "adapter_model.safetensors", tensors)
    with pytest.raises(AdapterError, match="not both"):
        convert_peft_to_gguf(half, tmp_path / "half.gguf")
    wrong = make_adapter(tmp_path / "wrong", base, layers=range(1), modules=("q_proj",))
    tensors = read_safetensors(wrong / "adapter_model.safetensors")
    tensors["base_model.model.model.layers.0.self_attn.q_proj.lora_A.weight"] = np.zeros((4, 77))
    write_safetensors(wrong / "adapter_model.safetensors", tensors)
    with pytest.raises(AdapterError, match="trained on another model"):
        convert_peft_to_gguf(wrong, tmp_path / "wrong.gguf", base_gguf=base)
    with pytest.raises(AdapterError, match=r"adapter_config\.json is missing"):
        convert_peft_to_gguf(tmp_path, tmp_path / "none.gguf")


def _last_logits(base: Path, lora: Path | None, text: str) -> np.ndarray:
    from llama_cpp import Llama

    extra = {"lora_path": str(lora)} if lora else {}
    llama = Llama(
        model_path=str(base), n_ctx=128, n_threads=1, logits_all=True, verbose=False, **extra
    )
    try:
        tokens = llama.tokenize(text.encode(), add_bos=True, special=True)
        llama.eval(tokens)
        return np.array(llama.scores[len(tokens) - 1])
    finally:
        llama.close()


def test_zero_adapter_changes_nothing_and_a_random_one_changes_logits(
    tmp_path: Path, base: Path
) -> None:
    zero = convert_peft_to_gguf(
        make_adapter(tmp_path / "zero", base, scale_b=0.0), tmp_path / "zero.gguf"
    )
    noisy = convert_peft_to_gguf(
        make_adapter(tmp_path / "noisy", base, scale_b=0.05), tmp_path / "noisy.gguf"
    )
    text = "The capital of France is"
    plain = _last_logits(base, None, text)
    np.testing.assert_allclose(_last_logits(base, zero, text), plain, atol=1e-4)
    assert np.abs(_last_logits(base, noisy, text) - plain).max() > 1.0


def test_backend_runs_an_adapter_by_path_or_peft_dir(
    tmp_path: Path, base: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(adapters.CACHE_ENV, str(tmp_path / "cache"))
    folder = make_adapter(tmp_path / "mine", base, scale_b=0.05)
    backend = LlamaCppBackend(adapter=folder, n_threads=1, n_ctx=512)
    assert backend.model == "gemma-3-270m-q4_k_m.gguf+lora:mine"
    assert backend._identity()["adapter"] == backend.adapter_digest
    options = CallOptions(max_tokens=8, retries=0)
    reply = backend.complete([ChatMessage(role="user", content="Say hi.")], options=options)
    assert reply.record.model.endswith("+lora:mine") and reply.record.output_tokens > 0
    converted = list((tmp_path / "cache").glob("mine-*.gguf"))
    assert len(converted) == 1 and backend.lora_path == converted[0]
    by_file = LlamaCppBackend(adapter=converted[0], n_threads=1, n_ctx=512)
    assert by_file.lora_path == converted[0] and by_file.model.endswith(
        "+lora:" + converted[0].name
    )
    base_only = LlamaCppBackend(adapter="none", n_threads=1)
    assert base_only.adapter is None and "adapter" not in base_only._identity()


def test_bad_adapter_options_say_what_exists(tmp_path: Path, base: Path) -> None:
    with pytest.raises(ValueError, match="neither a shipped adapter"):
        LlamaCppBackend(adapter="no-such-adapter")
    (tmp_path / "notes.txt").write_text("x", encoding="utf-8")
    with pytest.raises(ValueError, match="neither a shipped adapter"):
        LlamaCppBackend(adapter=tmp_path / "notes.txt")
    folder = make_adapter(tmp_path / "dora", base, layers=range(1), config={"use_dora": True})
    backend = LlamaCppBackend(adapter=folder, n_threads=1)
    with pytest.raises(BackendUnavailable, match="DoRA"):
        backend.complete([ChatMessage(role="user", content="hi")])
    config = json.loads((folder / "adapter_config.json").read_text(encoding="utf-8"))
    assert config["use_dora"] is True  # nothing was rewritten
    assert llamacpp.availability()[0]


def test_command_line_conversion_writes_adapter_gguf_beside_the_weights(
    tmp_path: Path, base: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from escagent.backends import lora_gguf

    folder = make_adapter(tmp_path / "cli", base, layers=range(16, 18))
    lora_gguf.main([str(folder)])
    assert "wrote" in capsys.readouterr().out
    written = {t.name for t in GGUFReader(str(folder / adapters.GGUF_FILE)).tensors}
    assert {n.split(".")[1] for n in written} == {"16", "17"}  # a layer subset converts as it is
    with pytest.raises(SystemExit, match="DoRA"):
        bad = make_adapter(tmp_path / "bad", base, layers=range(1), config={"use_dora": True})
        lora_gguf.main([str(bad)])
