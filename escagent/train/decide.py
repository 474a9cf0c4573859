"""One ``choices`` decision of a ``transformers`` model (base, or base plus adapter), the way the
embedded backend's grammar would constrain it: after ``{"choice": `` only digits that continue a
number of the menu are allowed, greedily, until the number is complete.

This is the training side's check that a trained adapter decides (held-out choice accuracy, the
CI test that the pipeline makes a valid choice); the backends run whole replies.
"""

from __future__ import annotations

from typing import Any

from escagent.backends.base import ChatMessage
from escagent.backends.chat_text import gemma_prompt

from .examples import CHOICE_PREFIX, digit_ids


def choose(model: Any, tokenizer: Any, messages: list[ChatMessage], count: int) -> int:
    """The menu number (1..``count``) the model picks greedily under the reply grammar."""
    import torch

    if count < 1:
        raise ValueError("a menu has at least one option")
    digits = digit_ids(tokenizer)
    ids = [
        tokenizer.bos_token_id,
        *tokenizer(gemma_prompt(messages) + CHOICE_PREFIX, add_special_tokens=False)["input_ids"],
    ]
    numbers = [str(n) for n in range(1, count + 1)]
    ends = [tokenizer(c, add_special_tokens=False)["input_ids"][0] for c in (",", "}")]
    written = ""
    while True:
        longer = {
            n[len(written)] for n in numbers if n.startswith(written) and len(n) > len(written)
        }
        complete = written in numbers
        if complete and not longer:
            return int(written)
        allowed = {digits[d]: d for d in longer}
        if complete:
            allowed.update(dict.fromkeys(ends, ""))
        with torch.no_grad():
            logits = model(input_ids=torch.tensor([ids]), logits_to_keep=1).logits[0, -1]
        token = max(allowed, key=lambda t: float(logits[t]))
        if allowed[token] == "":
            return int(written)
        written += allowed[token]
        ids.append(token)
