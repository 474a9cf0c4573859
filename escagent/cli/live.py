"""What the terminal shows while a model call runs: a spinner with the call's elapsed time and the
tokens streamed so far (a call of the embedded model can take minutes on a busy machine).

A call that is not streamed (a LangChain chat model without ``streaming``, the transformers
backend) reads ``not streamed`` instead of a count that would stay at 0, and when it ends its line
stays, with the output tokens its reply's usage reports: ``model call 3: gpt-4o (langchain) 41 s,
296 tokens (not streamed)``. Streamed calls' lines are erased when they end.

:func:`call_spinner` gives the :class:`~escagent.backends.watch.CallWatcher` a command installs
around its episodes (``with watching_calls(call_spinner(quiet)):``). It draws on stderr, only when
stderr is a terminal and ``--quiet`` was not given, and erases its line when the call ends, so
pipes, ``--json`` output and logs never see it; nothing of it reaches a record.
"""

from __future__ import annotations

import time
from typing import Any

#: Redraws per second (the elapsed time and the token count move between tokens too).
REFRESH_PER_SECOND = 8


class CallSpinner:
    """One transient line per model call: ``model call N: MODEL (BACKEND) 12 s, 57 tokens``."""

    def __init__(self, console: Any) -> None:
        self.console = console
        self.calls = 0
        self.what = ""
        self.started = 0.0
        self.tokens = 0
        self.streamed = True
        self.over = False
        self._spinner: Any = None
        self._live: Any = None

    def call_started(self, backend: str, model: str) -> None:
        from rich.live import Live
        from rich.spinner import Spinner

        self.calls += 1
        self.what = f"{model} ({backend})" if model else backend
        self.started = time.monotonic()
        self.tokens = 0
        self.streamed = True
        self.over = False
        self._spinner = Spinner("dots", text=self.text())
        self._live = Live(
            self,
            console=self.console,
            transient=True,
            refresh_per_second=REFRESH_PER_SECOND,
            redirect_stdout=False,
            redirect_stderr=False,
        )
        self._live.start()

    def call_tokens(self, tokens: int) -> None:
        self.tokens = tokens

    def call_not_streamed(self) -> None:
        self.streamed = False

    def call_ended(self) -> None:
        if self._live is not None:
            if not self.streamed:  # keep the line: its count was never shown while it ran
                self.over = True
                self._live.transient = False
            self._live.stop()
            self._live = None
        self.over = True

    def text(self) -> str:
        """The line's text now."""
        elapsed = time.monotonic() - self.started
        tokens = f"{self.tokens} token{'s' if self.tokens != 1 else ''}"
        if self.streamed:
            count = tokens
        else:
            count = f"{tokens} (not streamed)" if self.over else "not streamed"
        return f"model call {self.calls}: {self.what} {elapsed:.0f} s, {count}"

    def __rich__(self) -> Any:
        if self.over:  # the line that stays: no spinner glyph
            from rich.text import Text

            return Text(self.text())
        self._spinner.update(text=self.text())
        return self._spinner


def call_spinner(quiet: bool, console: Any | None = None) -> CallSpinner | None:
    """The spinner for a command's model calls, or None (``--quiet``, or stderr is not a
    terminal: a pipe or a log gets no spinner)."""
    if quiet:
        return None
    if console is None:
        from rich.console import Console

        console = Console(stderr=True)
    return CallSpinner(console) if console.is_terminal else None
