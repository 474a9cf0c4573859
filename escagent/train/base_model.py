"""The packaged Gemma 3 270M in ``transformers``, for training (the ``train`` extra).

``transformers`` reads the packaged GGUF (:func:`escagent.backends.llamacpp.default_model_path`)
directly, dequantising every tensor to float32; on the shared 2 cores that takes minutes. The
result is therefore cached once as ordinary safetensors (model and tokenizer) under the user
cache directory (``ESCAGENT_TRAIN_CACHE`` overrides it; tests pass a temporary folder), keyed by
the GGUF's name and size, and later loads read the cache in seconds. Nothing is downloaded.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path
from typing import Any

from escagent.backends.hf_models import EXTRA_MODULES, install_hint

CACHE_ENV = "ESCAGENT_TRAIN_CACHE"
#: What ``escagent train fit`` imports; each a module of the ``train`` extra (or of ``rl``).
REQUIRED = EXTRA_MODULES


class TrainUnavailable(RuntimeError):
    """The ``train`` extra is not installed here."""


def require_train() -> None:
    """Raise :class:`TrainUnavailable` naming the extra when a training dependency is missing."""
    missing = [name for name in REQUIRED if importlib.util.find_spec(name) is None]
    if missing:
        raise TrainUnavailable(f"{install_hint('training')}; missing here: {', '.join(missing)}")


def default_cache() -> Path:
    """Where dequantised copies of base models are kept."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override)
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("escagent")) / "train"


def gguf_path(path: Path | None = None) -> Path:
    """The GGUF to train on: ``path``, else the packaged Gemma 3 270M."""
    if path is not None:
        if not path.is_file():
            raise FileNotFoundError(f"no GGUF file at {path}")
        return path
    from escagent.backends.packaged_model import default_model_path

    return default_model_path()


def load_base(
    gguf: Path | None = None, cache: Path | None = None, *, keep: bool = True
) -> tuple[Any, Any]:
    """(model, tokenizer) of the GGUF in float32, from the dequantised cache when it exists
    (made on the first call; ``keep=False`` reads the GGUF and writes no cache). The model is in
    eval mode with every parameter frozen."""
    require_train()
    import torch
    from transformers import AutoModelForCausalLM, AutoTokenizer

    source = gguf_path(gguf)
    folder = (cache or default_cache()) / f"{source.stem}-{source.stat().st_size}"
    if not keep or not (folder / "config.json").is_file():
        model = AutoModelForCausalLM.from_pretrained(
            source.parent, gguf_file=source.name, dtype=torch.float32
        )
        tokenizer = AutoTokenizer.from_pretrained(source.parent, gguf_file=source.name)
        if not keep:
            return _frozen(model), tokenizer
        partial = folder.with_name(f".{folder.name}.{os.getpid()}.part")
        shutil.rmtree(partial, ignore_errors=True)
        _save_plain(model, tokenizer, partial)
        try:
            os.replace(partial, folder)
        except OSError:  # another process made it first
            shutil.rmtree(partial, ignore_errors=True)
    model = AutoModelForCausalLM.from_pretrained(folder, dtype=torch.float32)
    return _frozen(model), AutoTokenizer.from_pretrained(folder)


def _frozen(model: Any) -> Any:
    model.eval()
    model.requires_grad_(False)
    return model


def _save_plain(model: Any, tokenizer: Any, folder: Path) -> None:
    """Save a model read from a GGUF as ordinary float32 safetensors (transformers refuses
    ``save_pretrained`` on a GGUF-loaded model; its weights are dequantised already)."""
    from safetensors.torch import save_model

    folder.mkdir(parents=True)
    config = model.config
    if hasattr(config, "quantization_config"):
        delattr(config, "quantization_config")
    config.save_pretrained(folder)
    save_model(model, str(folder / "model.safetensors"))
    tokenizer.save_pretrained(folder)
