"""``transformers``: any Hugging Face causal LM (or a GGUF file) on CPU, with an optional peft
LoRA adapter.

``--backend transformers`` runs the packaged Gemma 3 270M GGUF (dequantized to float32 by
``transformers``) when no ``model`` is given, or any model directory / ``.gguf`` file; ``adapter``
attaches a peft LoRA adapter (a shipped adapter's name or a directory, see
:mod:`escagent.backends.adapters`). Loads are shared per process
(:mod:`escagent.backends.hf_models`).

The prompt is the embedded backend's exact text for the packaged model
(:func:`~escagent.backends.chat_text.gemma_prompt`, ``chat_format="gemma"``), else the
tokenizer's own chat template. Decoding is **not** grammar-constrained (``transformers`` has no
JSON-schema grammar): the reply is generated freely until the end of the model's turn and then
parsed and validated by the same code as every backend, so a reply off the schema, or a choice
off the menu, fails with the usual error kinds (``invalid_json``, ``schema``, ``truncated``) and
is retried with the next seed. That is the one semantic difference from ``llamacpp``; records say
``constrained: false`` in the backend identity.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .base import Backend, BackendUnavailable, CallOptions, ChatMessage, Generation, GenerationError
from .chat_text import END_OF_TURN, gemma_prompt

DEFAULT_MAX_TOKENS = 512


class TransformersBackend(Backend):
    """A ``transformers`` causal LM, optionally with a peft adapter (see the module docstring)."""

    name = "transformers"
    bound_schemas = True

    def __init__(
        self,
        model: str | Path | None = None,
        adapter: str | Path | None = None,
        chat_format: str | None = None,
        n_threads: int | None = None,
        max_string: int | None = None,
        max_items: int | None = None,
    ) -> None:
        from .adapters import NO_ADAPTER, peft_dir, shipped_adapters
        from .lora_gguf import adapter_digest

        self._model = model
        self.chat_format = chat_format or ("gemma" if model is None else None)
        if self.chat_format not in (None, "gemma"):
            raise ValueError(
                f"chat_format {self.chat_format!r}: the transformers backend knows 'gemma' "
                "(the embedded model's format) or none (the tokenizer's chat template)"
            )
        if adapter is None or str(adapter).strip().lower() in NO_ADAPTER:
            self._adapter_dir: Path | None = None
            self.adapter: str | None = None
            self.adapter_digest: str | None = None
        else:
            self._adapter_dir = peft_dir(adapter)
            self.adapter = (
                str(adapter) if str(adapter) in shipped_adapters() else self._adapter_dir.name
            )
            self.adapter_digest = adapter_digest(self._adapter_dir)
        base_name = Path(model).name if model is not None else "gemma-3-270m-q4_k_m.gguf"
        self.model = base_name + (f"+lora:{self.adapter}" if self.adapter else "")
        if n_threads is not None and n_threads < 1:
            raise ValueError(f"n_threads must be at least 1, got {n_threads}")
        self.n_threads = n_threads
        if max_string is not None:
            self.max_string = max_string
        if max_items is not None:
            self.max_items = max_items

    def loaded(self) -> Any:
        """The shared :class:`~escagent.backends.hf_models.LoadedModel` this backend runs."""
        from .hf_models import load_adapted, load_base

        if self._adapter_dir is None:
            return load_base(self._model)
        return load_adapted(self._model, self._adapter_dir)

    def prompt_ids(self, messages: list[ChatMessage], tokenizer: Any) -> list[int]:
        """The token ids of the prompt for ``messages`` (BOS included once)."""
        if self.chat_format == "gemma":
            return list(tokenizer(gemma_prompt(messages)).input_ids)
        if not getattr(tokenizer, "chat_template", None):
            raise BackendUnavailable(
                "this model's tokenizer has no chat template; pass chat_format=gemma or a model "
                "with one"
            )
        chat = [{"role": m.role, "content": m.content} for m in messages]
        text = tokenizer.apply_chat_template(chat, tokenize=False, add_generation_prompt=True)
        return list(tokenizer(text, add_special_tokens=False).input_ids)

    def _generate(
        self, messages: list[ChatMessage], json_schema: dict[str, Any] | None, options: CallOptions
    ) -> Generation:
        import torch

        loaded = self.loaded()
        tokenizer = loaded.tokenizer
        ids = self.prompt_ids(messages, tokenizer)
        stop_ids = [tokenizer.eos_token_id]
        end_turn = tokenizer.convert_tokens_to_ids(END_OF_TURN)
        if isinstance(end_turn, int) and end_turn != tokenizer.unk_token_id:
            stop_ids.append(end_turn)
        max_new = options.max_tokens or DEFAULT_MAX_TOKENS
        sampling: dict[str, Any] = (
            {"do_sample": True, "temperature": options.temperature}
            if options.temperature > 0
            else {"do_sample": False}
        )
        if options.timeout_s:
            sampling["max_time"] = options.timeout_s
        started = time.monotonic()
        with loaded.lock, torch.inference_mode():
            if self.n_threads is not None:
                torch.set_num_threads(self.n_threads)
            torch.manual_seed(options.seed)
            inputs = torch.tensor([ids])
            out = loaded.model.generate(
                input_ids=inputs,
                attention_mask=torch.ones_like(inputs),
                max_new_tokens=max_new,
                eos_token_id=stop_ids,
                pad_token_id=tokenizer.pad_token_id
                if tokenizer.pad_token_id is not None
                else stop_ids[0],
                top_k=None,
                top_p=None,
                **sampling,
                **options.extra,
            )
        new = [int(t) for t in out[0, len(ids) :]]
        ended = bool(new) and new[-1] in stop_ids
        text = tokenizer.decode(new[:-1] if ended else new, skip_special_tokens=True)
        if not ended and options.timeout_s and time.monotonic() - started >= options.timeout_s:
            raise GenerationError(
                "timeout",
                f"generation stopped at timeout_s={options.timeout_s} after {len(new)} tokens",
                text=text,
                input_tokens=len(ids),
                output_tokens=len(new),
            )
        return Generation(
            text=text,
            input_tokens=len(ids),
            output_tokens=len(new),
            stopped="stop" if ended else "length",
        )

    def _identity(self) -> dict[str, Any]:
        return {
            "chat_format": self.chat_format,
            "max_string": self.max_string,
            "max_items": self.max_items,
            "constrained": False,
            **({"adapter": self.adapter_digest} if self.adapter else {}),
        }


def availability(**kwargs: Any) -> tuple[bool, str]:
    """Quick check: torch, transformers (and peft for an adapter) importable; the model there."""
    import importlib.util

    from .hf_models import INSTALL_HINT

    needed = ["torch", "transformers", "gguf"] + (["peft"] if kwargs.get("adapter") else [])
    missing = [name for name in needed if importlib.util.find_spec(name) is None]
    if missing:
        return False, f"{', '.join(missing)} not installed; {INSTALL_HINT}"
    model = kwargs.get("model")
    if model:
        path = Path(model).expanduser()
        ok = (path.is_dir() and (path / "config.json").is_file()) or path.suffix == ".gguf"
        if not (ok and path.exists()):
            return False, f"model not found (a HF directory or .gguf file): {path}"
        return True, f"model {path}"
    from .llamacpp import availability as embedded

    usable, reason = embedded()
    return usable, f"{reason}, run in float32 by transformers" if usable else reason
