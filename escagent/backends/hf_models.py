"""Loading causal LMs with ``transformers`` (and LoRA adapters with ``peft``), once per process.

Any Hugging Face causal LM directory loads, and so does a GGUF file (``transformers`` dequantizes
it to float32: the packaged Gemma 3 270M, 268M parameters, takes 2-3 minutes on the busy 2 cores
here, mostly dequantizing, plus about 20 s for its 262k-token tokenizer). Loads are therefore
cached per process: the backend, the trainer and the tests share one copy of each base model.
A model with an adapter is a *copy* of the cached base with the adapter attached, so the base stays
usable as it is (peft adds its layers in place).

``transformers``, ``torch`` and ``peft`` are imported only here, only when a model is loaded
(the optional extra ``train`` installs them).
"""

from __future__ import annotations

import copy
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .base import BackendUnavailable

#: The optional extra holding torch, transformers, peft, gguf and safetensors: the transformers
#: backend's and ``escagent train``'s dependencies.
EXTRA = "train"
#: The modules of :data:`EXTRA`.
EXTRA_MODULES = ("torch", "transformers", "peft", "gguf", "safetensors")


def install_hint(who: str) -> str:
    """How to install the ``train`` extra, for a message saying that ``who`` needs it (the one
    wording of the backend's and the training commands' errors)."""
    return (
        f"{who} needs the optional extra '{EXTRA}' ({', '.join(EXTRA_MODULES)}): "
        f".venv/bin/pip install -e '.[{EXTRA}]' (or pip install 'escagent[{EXTRA}]')"
    )


INSTALL_HINT = install_hint("the transformers backend")


@dataclass(frozen=True)
class LoadedModel:
    """A loaded causal LM, its tokenizer, and what it was loaded from."""

    model: Any
    tokenizer: Any
    source: str
    adapter: str | None
    lock: threading.Lock


_bases: dict[str, LoadedModel] = {}
_adapted: dict[tuple[str, str], LoadedModel] = {}
_lock = threading.Lock()


def _modules() -> tuple[Any, Any]:
    try:
        import torch
        import transformers
    except ImportError:
        raise BackendUnavailable(f"transformers/torch are not importable; {INSTALL_HINT}") from None
    return torch, transformers


def model_source(model: str | Path | None) -> Path:
    """The model a ``model`` option names: a HF directory, a ``.gguf`` file, or (``None``) the
    packaged Gemma 3 270M GGUF."""
    if model is None:
        from .packaged_model import default_model_path

        return default_model_path()
    path = Path(model).expanduser()
    if path.is_dir() and (path / "config.json").is_file():
        return path
    if path.is_file() and path.suffix == ".gguf":
        return path
    raise BackendUnavailable(
        f"model {model!r} is neither a Hugging Face model directory (with config.json) nor a "
        ".gguf file"
    )


def load_base(model: str | Path | None = None) -> LoadedModel:
    """The process-wide base model and tokenizer for ``model`` (see :func:`model_source`), in
    float32, in eval mode. Do not train it in place: train :func:`fresh_copy` of it."""
    source = model_source(model)
    key = str(source)
    with _lock:
        if key in _bases:
            return _bases[key]
        torch, transformers = _modules()
        where, extra = (
            (str(source.parent), {"gguf_file": source.name})
            if source.suffix == ".gguf"
            else (str(source), {})
        )
        try:
            tokenizer = transformers.AutoTokenizer.from_pretrained(where, **extra)
            lm = transformers.AutoModelForCausalLM.from_pretrained(
                where, dtype=torch.float32, **extra
            )
        except (OSError, ValueError, ImportError) as err:
            raise BackendUnavailable(f"transformers could not load {source}: {err}") from None
        lm.eval()
        _bases[key] = LoadedModel(lm, tokenizer, key, None, threading.Lock())
        return _bases[key]


def register_base(model: Any, tokenizer: Any, source: str | Path | None = None) -> LoadedModel:
    """Make an already loaded base model the process-wide one for ``source`` (see
    :func:`model_source`), so that a caller that loaded it another way (the trainer's cached
    copy, a test session's one load) shares it with the backend instead of loading it again."""
    key = str(model_source(source))
    with _lock:
        if key not in _bases:
            model.eval()
            _bases[key] = LoadedModel(model, tokenizer, key, None, threading.Lock())
        return _bases[key]


def fresh_copy(base: LoadedModel) -> Any:
    """A deep copy of a loaded base model (about a second for 268M parameters), to train or to
    attach an adapter to without touching the shared base."""
    with base.lock:
        return copy.deepcopy(base.model)


def load_adapted(model: str | Path | None, adapter_dir: Path) -> LoadedModel:
    """The base model of ``model`` with the peft adapter in ``adapter_dir`` attached (cached)."""
    base = load_base(model)
    key = (base.source, str(adapter_dir.resolve()))
    with _lock:
        if key in _adapted:
            return _adapted[key]
    try:
        from peft import PeftModel
    except ImportError:
        raise BackendUnavailable(f"peft is not importable; {INSTALL_HINT}") from None
    try:
        adapted = PeftModel.from_pretrained(fresh_copy(base), str(adapter_dir))
    except (OSError, ValueError, KeyError, RuntimeError) as err:
        raise BackendUnavailable(
            f"peft could not attach the adapter {adapter_dir}: {err}"
        ) from None
    adapted.eval()
    loaded = LoadedModel(adapted, base.tokenizer, base.source, str(adapter_dir), threading.Lock())
    with _lock:
        return _adapted.setdefault(key, loaded)
