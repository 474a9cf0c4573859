"""Peft-shaped LoRA adapter directories for tests, built with numpy on the real base's shapes.

These are test adapters (random or zero), written under ``tmp_path``; never a trained model.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from escagent.backends.lora_gguf import MODULE_TO_GGUF, base_shapes

_KINDS = {
    "q_proj": "self_attn",
    "k_proj": "self_attn",
    "v_proj": "self_attn",
    "o_proj": "self_attn",
}


def write_safetensors(path: Path, tensors: dict[str, np.ndarray], dtype: str = "F32") -> None:
    """A safetensors file (header length, JSON header, raw little-endian data)."""
    header: dict[str, dict[str, object]] = {}
    blobs: list[bytes] = []
    offset = 0
    for name, array in tensors.items():
        if dtype == "BF16":
            bits = np.ascontiguousarray(array, dtype="<f4").view("<u4") >> 16
            blob = bits.astype("<u2").tobytes()
        else:
            blob = np.ascontiguousarray(array, dtype="<f4" if dtype == "F32" else "<f2").tobytes()
        header[name] = {
            "dtype": dtype,
            "shape": list(array.shape),
            "data_offsets": [offset, offset + len(blob)],
        }
        blobs.append(blob)
        offset += len(blob)
    raw = json.dumps(header).encode()
    path.write_bytes(struct.pack("<Q", len(raw)) + raw + b"".join(blobs))


def make_adapter(
    folder: Path,
    base_gguf: Path,
    *,
    rank: int = 4,
    alpha: float = 8.0,
    modules: tuple[str, ...] = ("q_proj", "down_proj"),
    layers: range | None = None,
    scale_b: float = 0.05,
    seed: int = 0,
    dtype: str = "F32",
    config: dict[str, object] | None = None,
) -> Path:
    """A peft LoRA directory for the base model ``base_gguf``: lora_A and lora_B drawn from a
    normal distribution (``scale_b=0`` gives the zero lora_B of an untrained adapter)."""
    _, shapes = base_shapes(base_gguf)
    count = 1 + max(int(name.split(".")[1]) for name in shapes if name.startswith("blk."))
    rng = np.random.default_rng(seed)
    tensors: dict[str, np.ndarray] = {}
    for layer in layers if layers is not None else range(count):
        for module in modules:
            out_dim, in_dim = shapes[f"blk.{layer}.{MODULE_TO_GGUF[module]}.weight"]
            prefix = f"base_model.model.model.layers.{layer}.{_KINDS.get(module, 'mlp')}.{module}"
            tensors[f"{prefix}.lora_A.weight"] = rng.normal(0, 0.05, (rank, in_dim))
            tensors[f"{prefix}.lora_B.weight"] = rng.normal(0, 1.0, (out_dim, rank)) * scale_b
    folder.mkdir(parents=True, exist_ok=True)
    write_safetensors(folder / "adapter_model.safetensors", tensors, dtype)
    settings: dict[str, object] = {
        "peft_type": "LORA",
        "r": rank,
        "lora_alpha": alpha,
        "target_modules": list(modules),
        "bias": "none",
        "base_model_name_or_path": str(base_gguf),
    }
    settings.update(config or {})
    (folder / "adapter_config.json").write_text(json.dumps(settings), encoding="utf-8")
    return folder
