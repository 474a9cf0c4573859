"""LoRA adapters by name or path: the shipped ones, a GGUF LoRA file, or a peft directory.

Shipped adapters live in the package under ``escagent/data/adapters/<name>/``: the peft directory
(``adapter_config.json``, ``adapter_model.safetensors``), its llama.cpp conversion
``adapter.gguf`` and a model card ``README.md``. Backends take an ``adapter`` option that is one of

* a shipped adapter's name (``escagent backends list`` shows them),
* a ``.gguf`` LoRA adapter file (llama.cpp's format; the embedded backend only),
* a peft adapter directory: the transformers backend loads it as it is; the embedded backend
  converts it once (:func:`~escagent.backends.lora_gguf.convert_peft_to_gguf`) into the adapter
  cache, keyed by the adapter's content hash (``ESCAGENT_ADAPTER_CACHE`` overrides the folder).
"""

from __future__ import annotations

import os
from pathlib import Path

from .lora_gguf import CONFIG_FILE, AdapterError, adapter_digest, convert_peft_to_gguf

#: The folder of shipped adapters (package data).
ADAPTERS_DIR = Path(__file__).resolve().parents[1] / "data" / "adapters"
GGUF_FILE = "adapter.gguf"
CARD_FILE = "README.md"
CACHE_ENV = "ESCAGENT_ADAPTER_CACHE"
#: ``adapter=`` values that mean "no adapter" (the untrained base model).
NO_ADAPTER = frozenset({"", "none", "base"})


def shipped_adapters() -> dict[str, Path]:
    """Name -> directory of every adapter shipped with the package."""
    if not ADAPTERS_DIR.is_dir():
        return {}
    return {
        d.name: d
        for d in sorted(ADAPTERS_DIR.iterdir())
        if d.is_dir() and (d / CONFIG_FILE).is_file()
    }


def cache_dir() -> Path:
    """Where converted adapters are kept (``ESCAGENT_ADAPTER_CACHE`` overrides)."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override)
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("escagent")) / "adapters"


def _unknown(spec: str) -> AdapterError:
    names = ", ".join(shipped_adapters()) or "none shipped in this build"
    return AdapterError(
        f"adapter {spec!r} is neither a shipped adapter ({names}), nor a .gguf LoRA file, nor a "
        f"peft adapter directory (holding {CONFIG_FILE})"
    )


def peft_dir(spec: str | Path) -> Path:
    """The peft adapter directory ``spec`` names (a shipped name or a directory)."""
    text = str(spec)
    shipped = shipped_adapters()
    if text in shipped:
        return shipped[text]
    path = Path(text).expanduser()
    if path.is_dir() and (path / CONFIG_FILE).is_file():
        return path
    if path.is_file() and path.suffix == ".gguf":
        raise AdapterError(
            f"{path} is a llama.cpp GGUF adapter; this backend needs the peft directory it was "
            "converted from"
        )
    raise _unknown(text)


def gguf_file(spec: str | Path, base_gguf: Path | None = None) -> Path:
    """The GGUF LoRA file for ``spec``: a shipped adapter's ``adapter.gguf``, a ``.gguf`` file as
    given, or a peft directory converted once into :func:`cache_dir` (checked against
    ``base_gguf`` when given)."""
    text = str(spec)
    shipped = shipped_adapters()
    if text in shipped and (shipped[text] / GGUF_FILE).is_file():
        return shipped[text] / GGUF_FILE
    path = Path(text).expanduser()
    if path.is_file():
        if path.suffix != ".gguf":
            raise AdapterError(f"{path}: a LoRA adapter file must be a .gguf file")
        return path
    directory = peft_dir(text)
    target = cache_dir() / f"{directory.name}-{adapter_digest(directory)}.gguf"
    if not target.is_file():
        convert_peft_to_gguf(directory, target, base_gguf=base_gguf)
    return target
