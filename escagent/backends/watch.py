"""Watching model calls while they run: the hook the CLI's spinner is drawn from.

A model call can take minutes (the embedded model on a busy machine), so whoever shows a user
what is happening installs a :class:`CallWatcher` for a block of code with
:func:`watching_calls`. :meth:`~escagent.backends.base.Backend.complete` then tells it when a call
starts and ends, and backends that can stream (llama.cpp, Ollama, LangChain and OpenAI-compatible
servers) report the output tokens generated so far through :func:`stream_progress`. A call that
is not streamed (a backend that cannot, ``Backend.streams = False``, or a LangChain chat model
without ``streaming``) says so (:meth:`CallWatcher.call_not_streamed`) and its token count, from
the reply's usage, reaches the watcher when the call ends, before ``call_ended``. Nothing of
it reaches a record: a watched call is the same call, with the same options and the same record,
as an unwatched one. Without a watcher (sweeps, tests, the library) every hook is a no-op and the
backends do not stream at all.

The watcher is held in a :class:`contextvars.ContextVar`; :func:`~.deadline.call_within` runs its
call in a copy of the caller's context, so progress from a backend's call thread reaches the
watcher of the thread that made the call. A call abandoned at its deadline stops reporting.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Protocol


class CallWatcher(Protocol):
    """Told about every model call in the block it watches (from any thread)."""

    def call_started(self, backend: str, model: str) -> None:
        """A call to ``model`` on ``backend`` begins (retries included, until it ends)."""

    def call_tokens(self, tokens: int) -> None:
        """Output tokens generated so far in this call (over all its attempts); for a call that
        is not streamed, once, as it ends: the count its replies' usage reports."""

    def call_not_streamed(self) -> None:
        """This call's tokens are not streamed: no count until it ends."""

    def call_ended(self) -> None:
        """The call is over (whatever its outcome)."""


@dataclass
class _Meter:
    """One call's progress: tokens of the attempts before this one, and whether it is over."""

    watcher: CallWatcher
    before: int = 0
    over: bool = False
    streamed: bool = True
    reported: bool = False  # whether any streamed count reached the watcher

    def update(self, tokens: int) -> None:
        if not self.over:
            self.reported = True
            self.watcher.call_tokens(self.before + max(0, tokens))

    def not_streamed(self) -> None:
        """The current attempt is not streamed: tell the watcher (once per call)."""
        if self.streamed and not self.over:
            self.streamed = False
            self.watcher.call_not_streamed()

    def settle(self, tokens: int) -> None:
        """The call's output tokens as its record counts them: reported when nothing was
        streamed, so the watcher learns the count at the end rather than never."""
        if not (self.streamed and self.reported) and not self.over:
            self.watcher.call_tokens(max(0, tokens))


_WATCHER: ContextVar[CallWatcher | None] = ContextVar("escagent_call_watcher", default=None)
_METER: ContextVar[_Meter | None] = ContextVar("escagent_call_meter", default=None)


@contextlib.contextmanager
def watching_calls(watcher: CallWatcher | None) -> Iterator[None]:
    """Report every model call made in this block (in this context) to ``watcher``; ``None``
    watches nothing (so callers need no branch for ``--quiet``)."""
    token = _WATCHER.set(watcher)
    try:
        yield
    finally:
        _WATCHER.reset(token)


def watched() -> bool:
    """Whether the current call is watched: backends stream only then."""
    return _METER.get() is not None


def stream_progress(tokens: int) -> None:
    """A streaming backend's report: ``tokens`` output tokens so far in the current attempt."""
    meter = _METER.get()
    if meter is not None:
        meter.update(tokens)


@contextlib.contextmanager
def metered_call(backend: str, model: str) -> Iterator[_Meter | None]:
    """Around one :meth:`~escagent.backends.base.Backend.complete`: tells the watcher, if there
    is one, that the call starts and ends; the meter's ``before`` is advanced per attempt."""
    watcher = _WATCHER.get()
    if watcher is None:
        yield None
        return
    meter = _Meter(watcher)
    token = _METER.set(meter)
    watcher.call_started(backend, model)
    try:
        yield meter
    finally:
        meter.over = True
        _METER.reset(token)
        watcher.call_ended()


def not_streamed() -> None:
    """A backend's report: the current call is not streamed (its count comes when it ends)."""
    meter = _METER.get()
    if meter is not None:
        meter.not_streamed()


def progress_reporter() -> Callable[[int], None] | None:
    """:func:`stream_progress` bound to the current call, for code that reports from elsewhere
    (a library's callback thread); None when the call is not watched."""
    meter = _METER.get()
    return meter.update if meter is not None else None
