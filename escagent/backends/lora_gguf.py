"""A peft LoRA adapter directory as a llama.cpp GGUF LoRA adapter file.

``escagent train fit`` writes a plain peft adapter (``adapter_config.json`` and
``adapter_model.safetensors``) trained on the packaged Gemma 3 270M; the embedded backend runs it
through llama.cpp, which reads LoRA adapters only as GGUF files. :func:`convert_peft_to_gguf`
writes that file with the ``gguf`` package (no torch, no transformers needed).

llama.cpp's conventions for a LoRA adapter GGUF, which this module follows:

* metadata ``general.type = "adapter"``, ``adapter.type = "lora"``, ``adapter.lora.alpha``
  (float) and ``general.architecture`` equal to the base model's (llama.cpp refuses a mismatch);
* for every adapted base tensor ``blk.N.<name>.weight`` a pair ``blk.N.<name>.weight.lora_a`` and
  ``.lora_b``; peft's ``lora_A`` (shape ``(r, in)``) and ``lora_B`` (``(out, r)``) are written
  untransposed, which in GGUF's reversed dimension order is ``ne = [in, r]`` and ``[r, out]``:
  llama.cpp checks ``a.ne[0] == W.ne[0]``, ``b.ne[1] == W.ne[1]`` and ``a.ne[1] == b.ne[0]``;
* the applied scale is ``lora_scale * alpha / r`` with ``r = b.ne[0]``; rank-stabilised LoRA
  (``use_rslora``, scale ``alpha / sqrt(r)``) is therefore written as ``alpha * sqrt(r)``.

The peft module names of a Gemma 3 decoder layer map to llama.cpp's tensor names as in
:data:`MODULE_TO_GGUF`. Anything else in the adapter (DoRA magnitudes, embeddings, per-module
ranks, trained biases, ``modules_to_save``) has no GGUF LoRA equivalent and is refused with a
:class:`AdapterError` saying so, never dropped silently.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

CONFIG_FILE = "adapter_config.json"
WEIGHTS_FILE = "adapter_model.safetensors"
#: peft module name (the last part of the module path) -> llama.cpp tensor name inside ``blk.N``.
MODULE_TO_GGUF: dict[str, str] = {
    "q_proj": "attn_q",
    "k_proj": "attn_k",
    "v_proj": "attn_v",
    "o_proj": "attn_output",
    "gate_proj": "ffn_gate",
    "up_proj": "ffn_up",
    "down_proj": "ffn_down",
}
_KEY = re.compile(
    r"(?:^|\.)layers\.(?P<layer>\d+)\.(?:self_attn|mlp)\.(?P<module>[a-z_]+)"
    r"\.lora_(?P<which>[AB])(?:\.[A-Za-z0-9_-]+)?\.weight$"
)
#: safetensors dtype -> numpy dtype (BF16 is widened to float32 by hand: numpy has no bfloat16).
_DTYPES = {"F32": np.float32, "F16": np.float16, "F64": np.float64}


class AdapterError(ValueError):
    """The adapter cannot be converted or used; the message says why and what to do."""


@dataclass(frozen=True)
class LoraSpec:
    """What a peft LoRA adapter is, as far as llama.cpp cares."""

    rank: int
    alpha: float
    #: alpha as written to the GGUF so that llama.cpp's ``alpha / r`` equals peft's scaling
    gguf_alpha: float
    base_model: str
    target_modules: tuple[str, ...]


def read_config(adapter_dir: Path) -> tuple[dict[str, Any], LoraSpec]:
    """``adapter_config.json`` of ``adapter_dir`` and its :class:`LoraSpec`, or an
    :class:`AdapterError` for a directory that is not a convertible peft LoRA adapter."""
    path = adapter_dir / CONFIG_FILE
    if not path.is_file():
        raise AdapterError(
            f"{adapter_dir} is not a peft adapter directory: {CONFIG_FILE} is missing "
            "(expected the folder written by `escagent train fit` / save_pretrained)"
        )
    try:
        config = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise AdapterError(f"{path}: not readable JSON ({err})") from None
    if not isinstance(config, dict):
        raise AdapterError(f"{path}: expected a JSON object")
    if str(config.get("peft_type", "")).upper() != "LORA":
        raise AdapterError(f"{path}: peft_type is {config.get('peft_type')!r}; only LORA converts")
    refused = {
        "use_dora": "DoRA magnitudes have no GGUF LoRA equivalent",
        "rank_pattern": "per-module ranks are not supported; train one r for all modules",
        "alpha_pattern": "per-module alphas are not supported; train one lora_alpha",
        "modules_to_save": "fully trained modules cannot be expressed as a LoRA adapter",
    }
    for key, why in refused.items():
        if config.get(key):
            raise AdapterError(f"{path}: {key} is set ({config[key]!r}): {why}")
    if config.get("bias", "none") != "none":
        raise AdapterError(f"{path}: bias={config['bias']!r}; a GGUF LoRA holds no biases")
    try:
        rank = int(config["r"])
        alpha = float(config.get("lora_alpha", rank))
    except (KeyError, TypeError, ValueError):
        raise AdapterError(f"{path}: r and lora_alpha must be numbers") from None
    if rank < 1:
        raise AdapterError(f"{path}: r must be at least 1, got {rank}")
    gguf_alpha = alpha * math.sqrt(rank) if config.get("use_rslora") else alpha
    targets = config.get("target_modules") or ()
    targets = (targets,) if isinstance(targets, str) else tuple(targets)
    spec = LoraSpec(
        rank, alpha, gguf_alpha, str(config.get("base_model_name_or_path", "")), targets
    )
    return config, spec


def read_safetensors(path: Path) -> dict[str, np.ndarray]:
    """Every tensor of a safetensors file as a float32 numpy array.

    The format is an 8-byte little-endian header length, a JSON header (name -> dtype, shape,
    byte offsets) and the raw data; read directly so that BF16 adapters convert too.
    """
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise AdapterError(f"cannot read {path}: {err}") from None
    if len(raw) < 8:
        raise AdapterError(f"{path}: too short to be a safetensors file")
    (size,) = struct.unpack("<Q", raw[:8])
    try:
        header = json.loads(raw[8 : 8 + size])
    except ValueError:
        raise AdapterError(f"{path}: the safetensors header is not JSON") from None
    base = 8 + size
    out: dict[str, np.ndarray] = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        dtype, shape = info.get("dtype"), tuple(info.get("shape", ()))
        start, end = (base + int(x) for x in info["data_offsets"])
        chunk = raw[start:end]
        if dtype == "BF16":
            halves = np.frombuffer(chunk, dtype="<u2").astype(np.uint32) << 16
            array = halves.view(np.float32)
        elif dtype in _DTYPES:
            array = np.frombuffer(chunk, dtype=np.dtype(_DTYPES[dtype]).newbyteorder("<"))
        else:
            raise AdapterError(f"{path}: tensor {name} has dtype {dtype}; expected F32/F16/BF16")
        out[name] = array.reshape(shape).astype(np.float32)
    return out


def gguf_tensors(adapter_dir: Path) -> tuple[LoraSpec, dict[str, np.ndarray]]:
    """The adapter's spec and its tensors under llama.cpp's names (``blk.N.attn_q.weight.lora_a``).

    Every tensor must be a ``lora_A``/``lora_B`` of a module in :data:`MODULE_TO_GGUF`, and every
    module must have both, of rank ``r``.
    """
    _, spec = read_config(adapter_dir)
    weights_path = adapter_dir / WEIGHTS_FILE
    if not weights_path.is_file():
        raise AdapterError(
            f"{adapter_dir}: {WEIGHTS_FILE} is missing (only safetensors adapters convert)"
        )
    pairs: dict[str, dict[str, np.ndarray]] = {}
    for key, array in read_safetensors(weights_path).items():
        match = _KEY.search(key)
        if match is None or match["module"] not in MODULE_TO_GGUF:
            raise AdapterError(
                f"{weights_path}: tensor {key!r} is not a LoRA A/B matrix of a decoder-layer "
                f"projection ({', '.join(MODULE_TO_GGUF)}); it cannot go into a GGUF LoRA"
            )
        base = f"blk.{int(match['layer'])}.{MODULE_TO_GGUF[match['module']]}.weight"
        if array.ndim != 2:
            raise AdapterError(f"{weights_path}: {key} has shape {array.shape}; expected 2-D")
        pairs.setdefault(base, {})[match["which"]] = array
    if not pairs:
        raise AdapterError(f"{weights_path}: holds no LoRA tensors")
    tensors: dict[str, np.ndarray] = {}
    for base, pair in sorted(pairs.items(), key=lambda kv: _tensor_order(kv[0])):
        if set(pair) != {"A", "B"}:
            raise AdapterError(f"{weights_path}: {base} has lora_{''.join(pair)} but not both")
        a, b = pair["A"], pair["B"]
        if a.shape[0] != spec.rank or b.shape[1] != spec.rank:
            raise AdapterError(
                f"{weights_path}: {base}: lora_A {a.shape} / lora_B {b.shape} do not have "
                f"rank r={spec.rank}"
            )
        tensors[f"{base}.lora_a"] = np.ascontiguousarray(a)
        tensors[f"{base}.lora_b"] = np.ascontiguousarray(b)
    return spec, tensors


def _tensor_order(name: str) -> tuple[int, str]:
    return int(name.split(".")[1]), name


#: GGUF metadata value type -> byte size of a fixed-size scalar (8: string, 9: array).
_SCALAR_SIZES = {0: 1, 1: 1, 2: 2, 3: 2, 4: 4, 5: 4, 6: 4, 7: 1, 10: 8, 11: 8, 12: 8}


def base_shapes(gguf_path: Path) -> tuple[str, dict[str, tuple[int, ...]]]:
    """Architecture and tensor shapes (numpy order: ``(out, in)``) of a base GGUF model.

    Only the header is read, by hand: ``gguf.GGUFReader`` builds a numpy view of every element
    of every metadata array, which for Gemma's 262k-token vocabulary takes 40 s here; skipping
    them takes well under a second.
    """
    import mmap

    with (
        gguf_path.open("rb") as handle,
        mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as buf,
    ):
        if buf[:4] != b"GGUF":
            raise AdapterError(f"{gguf_path} is not a GGUF file")
        version, n_tensors, n_kv = struct.unpack_from("<IQQ", buf, 4)
        if version < 2:
            raise AdapterError(f"{gguf_path}: GGUF version {version} is too old")
        pos = 24
        arch = ""

        def string(at: int) -> tuple[str, int]:
            (size,) = struct.unpack_from("<Q", buf, at)
            return bytes(buf[at + 8 : at + 8 + size]).decode("utf-8", "replace"), at + 8 + size

        def skip(kind: int, at: int) -> int:
            if kind in _SCALAR_SIZES:
                return at + _SCALAR_SIZES[kind]
            if kind == 8:
                (size,) = struct.unpack_from("<Q", buf, at)
                return at + 8 + size
            if kind == 9:
                inner, count = struct.unpack_from("<IQ", buf, at)
                at += 12
                if inner in _SCALAR_SIZES:
                    return at + count * _SCALAR_SIZES[inner]
                for _ in range(count):
                    at = skip(inner, at)
                return at
            raise AdapterError(f"{gguf_path}: unknown GGUF metadata type {kind}")

        for _ in range(n_kv):
            key, pos = string(pos)
            (kind,) = struct.unpack_from("<I", buf, pos)
            pos += 4
            if key == "general.architecture" and kind == 8:
                arch, pos = string(pos)
            else:
                pos = skip(kind, pos)
        shapes: dict[str, tuple[int, ...]] = {}
        for _ in range(n_tensors):
            name, pos = string(pos)
            (n_dims,) = struct.unpack_from("<I", buf, pos)
            dims = struct.unpack_from(f"<{n_dims}Q", buf, pos + 4)
            pos += 4 + 8 * n_dims + 4 + 8  # dims, ggml type, data offset
            shapes[name] = tuple(int(n) for n in reversed(dims))
    return arch, shapes


def convert_peft_to_gguf(
    adapter_dir: str | Path,
    out_file: str | Path,
    *,
    base_gguf: str | Path | None = None,
    architecture: str = "gemma3",
    dtype: str = "f32",
) -> Path:
    """Write ``adapter_dir`` (a peft LoRA) as a llama.cpp GGUF LoRA file ``out_file``.

    With ``base_gguf`` the architecture is read from the base model and every adapted tensor's
    shape is checked against it, so a mismatch fails here with the tensor's name rather than
    inside llama.cpp. ``dtype`` is ``f32`` or ``f16`` (llama.cpp takes both for LoRA tensors).
    The file is written to a temporary name and renamed into place.
    """
    import gguf

    adapter_dir, out_file = Path(adapter_dir), Path(out_file)
    spec, tensors = gguf_tensors(adapter_dir)
    if dtype not in ("f32", "f16"):
        raise AdapterError(f"dtype must be f32 or f16, got {dtype!r}")
    if base_gguf is not None:
        architecture, shapes = base_shapes(Path(base_gguf))
        _check_shapes(tensors, shapes, Path(base_gguf))
    partial = out_file.with_name(f".{out_file.name}.{os.getpid()}.part")
    out_file.parent.mkdir(parents=True, exist_ok=True)
    writer = gguf.GGUFWriter(str(partial), arch=architecture)
    try:
        writer.add_type(gguf.GGUFType.ADAPTER)
        writer.add_string(gguf.Keys.Adapter.TYPE, "lora")
        writer.add_float32(gguf.Keys.Adapter.LORA_ALPHA, float(spec.gguf_alpha))
        writer.add_name(adapter_dir.name)
        np_dtype = np.float16 if dtype == "f16" else np.float32
        for name, array in tensors.items():
            writer.add_tensor(name, array.astype(np_dtype))
        writer.write_header_to_file()
        writer.write_kv_data_to_file()
        writer.write_tensors_to_file()
    finally:
        writer.close()
    os.replace(partial, out_file)
    return out_file


def _check_shapes(
    tensors: dict[str, np.ndarray], shapes: dict[str, tuple[int, ...]], base: Path
) -> None:
    for name, array in tensors.items():
        weight = name.rsplit(".", 1)[0]
        if weight not in shapes:
            raise AdapterError(f"the adapter adapts {weight}, which {base} does not have")
        out_dim, in_dim = shapes[weight]
        expected = (
            (array.shape[0], in_dim) if name.endswith("lora_a") else (out_dim, array.shape[1])
        )
        if array.shape != expected:
            raise AdapterError(
                f"{name}: shape {array.shape} does not fit {weight} of {base} "
                f"(out, in) = {(out_dim, in_dim)}; was the adapter trained on another model?"
            )


def adapter_digest(adapter_dir: Path) -> str:
    """A short content hash of a peft adapter directory (config and weights)."""
    digest = hashlib.sha256()
    for name in (CONFIG_FILE, WEIGHTS_FILE):
        digest.update((adapter_dir / name).read_bytes())
    return digest.hexdigest()[:16]


def file_digest(path: Path) -> str:
    """A short content hash of a file (a GGUF adapter), for replay-cache keys."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


def main(argv: list[str] | None = None) -> None:
    """``python -m escagent.backends.lora_gguf ADAPTER_DIR [OUT.gguf]``: convert a peft adapter
    (default output: ``ADAPTER_DIR/adapter.gguf``, the name a shipped adapter's file has), its
    shapes checked against the packaged Gemma 3 270M."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if not 1 <= len(args) <= 2:
        raise SystemExit("usage: python -m escagent.backends.lora_gguf ADAPTER_DIR [OUT.gguf]")
    from .packaged_model import default_model_path

    folder = Path(args[0])
    out = Path(args[1]) if len(args) == 2 else folder / "adapter.gguf"
    try:
        written = convert_peft_to_gguf(folder, out, base_gguf=default_model_path())
    except AdapterError as err:
        raise SystemExit(f"error: {err}") from None
    print(f"wrote {written} ({written.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
