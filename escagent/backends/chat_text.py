"""The exact prompt text the embedded backend sends to llama.cpp for a list of chat messages.

The packaged Gemma 3 270M runs under llama-cpp's ``chat_format="gemma"``
(:mod:`escagent.backends.llamacpp`): system messages are folded into the first user turn
(:func:`~escagent.backends.llamacpp.fold_system`) and every turn is wrapped in Gemma's turn
markers, the prompt ending with the opened model turn. Training (``escagent train``) and any
other backend that must see what llama.cpp sees (a ``transformers`` backend with the same
weights) build the string here; a test compares it with llama-cpp's own formatter.

The BOS token is not part of the text: llama.cpp and the Hugging Face Gemma tokenizer each add it
once when tokenizing. A reply ends with :data:`END_OF_TURN` (llama-cpp's stop string).
"""

from __future__ import annotations

from collections.abc import Sequence

from .base import ChatMessage, as_messages
from .llamacpp import fold_system

START_USER = "<start_of_turn>user\n"
START_MODEL = "<start_of_turn>model\n"
END_OF_TURN = "<end_of_turn>"
_ROLE_TAGS = {"user": START_USER, "assistant": START_MODEL}


def gemma_prompt(messages: Sequence[ChatMessage | dict[str, str]]) -> str:
    """The prompt text llama.cpp's ``gemma`` chat format sends for ``messages`` (without BOS),
    ending where the model's reply starts."""
    parts = []
    for message in fold_system(as_messages(messages)):
        role = message["role"]
        if role not in _ROLE_TAGS:
            raise ValueError(f"the gemma chat format has no role {role!r} (user or assistant)")
        parts.append(f"{_ROLE_TAGS[role]}{message['content']}{END_OF_TURN}\n")
    return "".join(parts) + START_MODEL
