"""Expert decisions as token ids, and the tokenizer facts the loss and the metrics rely on.

An example is the exact prompt llama.cpp would be sent (BOS added), then the expert's reply and the
end-of-turn token (:func:`encode`); examples are weighted by their chosen number
(:func:`choice_weights`), split by level (:func:`split_levels`) and batched by length
(:func:`batches`, :func:`schedule`) for :mod:`escagent.train.fit`.
"""

from __future__ import annotations

import hashlib
import json
import random
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from escagent.backends.base import ChatMessage
from escagent.backends.chat_text import END_OF_TURN, gemma_prompt
from escagent.planning.advice import advised_option
from escagent.types import TrainExample

#: The reply text before the chosen number (see :func:`escagent.train.teacher.reply_text`).
CHOICE_PREFIX = '{"choice": '


class FitError(ValueError):
    """Settings or data that cannot be trained on; says what to change."""


@dataclass
class Encoded:
    """An example as token ids: the prompt (with BOS) and the reply (with the end of turn)."""

    prompt: list[int]
    reply: list[int]
    choice: int
    options: int
    level: str
    choice_at: int  # index of the chosen number's first token in ``reply``
    weight: float = 1.0  # the example's weight in the loss (see ``FitConfig.balance``)
    condition: str = ""  # the data condition (world model and expert) the example comes from
    # The option the prompt's [Safe experiment] section names, if any: a model may score by
    # copying it, so the held-out metrics count what copying it alone scores.
    advised: int | None = None

    @property
    def length(self) -> int:
        return len(self.prompt) + len(self.reply) - 1

    def key(self) -> str:
        return hashlib.sha256(json.dumps([self.prompt, self.reply]).encode()).hexdigest()[:24]


def encode(example: TrainExample, tokenizer: Any) -> Encoded:
    """Token ids of an example, exactly as llama.cpp tokenises the prompt and its reply."""
    messages = [ChatMessage.model_validate(m) for m in example.messages]
    prompt = tokenizer(gemma_prompt(messages), add_special_tokens=False)["input_ids"]
    prompt = [tokenizer.bos_token_id, *prompt]
    reply = tokenizer(example.reply + END_OF_TURN, add_special_tokens=False)["input_ids"]
    prefix = tokenizer(CHOICE_PREFIX, add_special_tokens=False)["input_ids"]
    if reply[: len(prefix)] != prefix:
        raise FitError(
            f"a reply of level {example.level} does not start with {CHOICE_PREFIX!r}: the data "
            "must be one-choice replies of the choices interface (escagent train data)"
        )
    return Encoded(
        prompt,
        reply,
        example.choice,
        example.options,
        example.level,
        len(prefix),
        condition=example.condition,
        advised=advised_option(_last_user(messages)),
    )


def _last_user(messages: Sequence[ChatMessage]) -> str:
    """The text of the turn's user message (where the [Safe experiment] section is)."""
    return next((m.content for m in reversed(messages) if m.role == "user"), "")


def choice_weights(choices: Sequence[int], balance: float) -> list[float]:
    """Example weights ``count(choice) ** -balance``, scaled to mean 1 (``balance`` 0: all 1)."""
    if not choices:
        return []
    counts = Counter(choices)
    raw = [counts[c] ** -balance for c in choices]
    scale = len(raw) / sum(raw)
    return [w * scale for w in raw]


def split_levels(levels: Sequence[str], fraction: float, seed: int) -> set[str]:
    """The held-out levels: ``fraction`` of the distinct levels (at least one when there are two
    or more and ``fraction`` > 0), drawn from the seed."""
    names = sorted(set(levels))
    if fraction <= 0 or len(names) < 2:
        return set()
    count = min(len(names) - 1, max(1, round(fraction * len(names))))
    return set(random.Random(seed).sample(names, count))


def batches(items: Sequence[Encoded], size: int) -> list[list[int]]:
    """Indices of ``items`` grouped by length, ``size`` a group."""
    order = sorted(range(len(items)), key=lambda i: (items[i].length, i))
    return [order[k : k + size] for k in range(0, len(order), size)]


def schedule(groups: int, steps: int, seed: int) -> list[int]:
    """The group trained at each step: every group once per epoch, epochs shuffled from the
    seed (so step ``s`` trains the same group in a resumed run)."""
    out: list[int] = []
    epoch = 0
    while len(out) < steps:
        order = list(range(groups))
        random.Random(f"{seed}:{epoch}").shuffle(order)
        out.extend(order)
        epoch += 1
    return out[:steps]


def step_batches(
    items: Sequence[Encoded], size: int, steps: int, seed: int, grouping: str = "length"
) -> list[list[int]]:
    """The indices of ``items`` trained at each of ``steps`` steps, every item once per epoch
    (so step ``s`` trains the same examples in a resumed run).

    ``length``: fixed groups of similar length (:func:`batches`), their order shuffled each
    epoch; little padding, but neighbouring decisions of one episode, alike in length and
    prompt, share a batch. ``mixed``: each epoch a fresh shuffle of all items cut into groups,
    so a batch mixes episodes; padding only costs where layers below the last are adapted."""
    if grouping == "length":
        groups = batches(items, size)
        return [groups[g] for g in schedule(len(groups), steps, seed)]
    if grouping != "mixed":
        raise FitError(f"unknown grouping {grouping!r}: length or mixed")
    out: list[list[int]] = []
    epoch = 0
    while len(out) < steps:
        order = list(range(len(items)))
        random.Random(f"{seed}:mixed:{epoch}").shuffle(order)
        out.extend(order[k : k + size] for k in range(0, len(order), size))
        epoch += 1
    return out[:steps]


def digit_ids(tokenizer: Any) -> dict[str, int]:
    """Token id of each digit (Gemma's tokenizer splits numbers into digits)."""
    out = {}
    for d in "0123456789":
        ids = tokenizer(d, add_special_tokens=False)["input_ids"]
        if len(ids) != 1:
            raise FitError(f"the tokenizer does not write the digit {d} as one token")
        out[d] = ids[0]
    return out


def end_ids(tokenizer: Any) -> list[int]:
    """The tokens that may end the number under the reply grammar (as :mod:`.decide` allows)."""
    return [tokenizer(c, add_special_tokens=False)["input_ids"][0] for c in (",", "}")]
