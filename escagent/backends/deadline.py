"""A deadline around a whole backend call.

HTTP clients bound each read, not the call: a server that sends one byte every two seconds keeps
a request with a 5-second read timeout alive for ever. :func:`call_within` runs the call in a
daemon thread and gives up when ``timeout_s`` has passed since it began, so the caller (and the
episode) moves on; the abandoned call ends in the background when its server lets it. The
thread runs in a copy of the caller's context, so a call watcher (:mod:`.watch`) sees its progress.
"""

from __future__ import annotations

import contextvars
import threading
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def call_within(fn: Callable[[], T], timeout_s: float | None, what: str = "the call") -> T:
    """``fn()``, or ``TimeoutError`` once ``timeout_s`` seconds have passed (None or 0: wait)."""
    if not timeout_s:
        return fn()
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = fn()
        except BaseException as err:  # handed to the caller below
            box["error"] = err

    context = contextvars.copy_context()
    worker = threading.Thread(
        target=context.run, args=(target,), daemon=True, name="escagent-backend-call"
    )
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        raise TimeoutError(f"{what} did not finish within timeout_s={timeout_s:g} (whole call)")
    if "error" in box:
        raise box["error"]
    value: T = box["value"]
    return value
