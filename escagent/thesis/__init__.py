"""The thesis' single-shot baseline, reproduced exactly: encodings, prompts, action conversion.

Everything here mirrors the thesis' code (W. Xia, Tufts, 2025) byte for byte, quirks included, so
that new agents are compared with the published baseline on equal terms. Our own, general state
descriptions live elsewhere; do not build on these.
"""

from .actions import UDLR_NAMES, lrf_to_udlr, udlr_to_lrf
from .encoding import ENCODERS, encode, matrix_encoding, text_encoding
from .prompting import (
    ActionPlan,
    bounded_action_plan,
    build_messages,
    gold_nlwm,
    nlwm_block,
    system_message,
    user_prompt,
)

__all__ = [
    "ENCODERS",
    "UDLR_NAMES",
    "ActionPlan",
    "bounded_action_plan",
    "build_messages",
    "encode",
    "gold_nlwm",
    "lrf_to_udlr",
    "matrix_encoding",
    "nlwm_block",
    "system_message",
    "text_encoding",
    "udlr_to_lrf",
    "user_prompt",
]
