"""The spinner shown while a model call runs: call number, model, elapsed time and streamed
tokens on a terminal's stderr, erased when the call ends; nothing with ``--quiet`` or when stderr
is a pipe (CliRunner's output is one)."""

from __future__ import annotations

import io
import json
import re
from typing import Any

from rich.console import Console
from typer.testing import CliRunner

from escagent.backends import CallOptions, ScriptedBackend
from escagent.backends.watch import stream_progress, watching_calls
from escagent.cli import app
from escagent.cli.live import CallSpinner, call_spinner

REPLY = json.dumps({"plan": "go right", "actionSeq": [0] * 14})


def _terminal() -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, force_terminal=True, width=100, color_system=None), out


def test_spinner_only_on_a_terminal_and_never_when_quiet() -> None:
    terminal, _ = _terminal()
    pipe = Console(file=io.StringIO(), force_terminal=False)
    assert isinstance(call_spinner(False, terminal), CallSpinner)
    assert call_spinner(True, terminal) is None
    assert call_spinner(False, pipe) is None


def test_spinner_shows_the_call_and_its_tokens_then_erases_its_line() -> None:
    console, out = _terminal()
    spinner = CallSpinner(console)
    lines: list[str] = []

    class Streaming(ScriptedBackend):
        streams = True

        def _generate(self, messages: Any, json_schema: Any, options: CallOptions) -> Any:
            for n in (1, 2, 3):
                stream_progress(n)
            lines.append(spinner.text())
            spinner._live.refresh()  # draw now (the live view also redraws on its own)
            return super()._generate(messages, json_schema, options)

    backend = Streaming([REPLY, REPLY])
    with watching_calls(spinner):
        backend.complete([{"role": "user", "content": "go"}])
        backend.complete([{"role": "user", "content": "go"}])
    assert len(lines) == 2  # the seconds are whatever the busy machine took
    for number, line in enumerate(lines, start=1):
        assert re.fullmatch(rf"model call {number}: scripted \(scripted\) \d+ s, 3 tokens", line)
    drawn = out.getvalue()
    assert "model call 1: scripted (scripted)" in drawn and "3 tokens" in drawn
    assert spinner._live is None  # stopped: transient, the line is erased
    assert drawn.endswith("\r\x1b[1A\x1b[2K")  # cursor back up over the line, line cleared


def test_run_in_a_pipe_prints_no_spinner_with_or_without_quiet() -> None:
    runner = CliRunner()
    args = ["run", "--agent", "single-shot", "--level", "lvl_1", "--no-png"]
    args += ["--backend", "scripted", "--backend-opt", f"replies={json.dumps([REPLY])}"]
    for extra in ([], ["--quiet"], ["-q", "--format", "json"]):
        result = runner.invoke(app, [*args, *extra], catch_exceptions=False)
        assert result.exit_code == 0, result.output
        assert "model call" not in result.output and "\x1b[" not in result.output
    assert json.loads(result.stdout)["completed"] is True


def test_a_call_that_is_not_streamed_says_so_and_keeps_its_count_line() -> None:
    """A LangChain chat model without ``streaming`` showed 0 tokens for the whole call: now the
    line reads "not streamed" while it runs and stays, with the reply's usage count, at the end."""
    from langchain_core.language_models.fake_chat_models import GenericFakeChatModel
    from langchain_core.messages import AIMessage

    from escagent.backends import make_backend

    console, out = _terminal()
    spinner = CallSpinner(console)
    during: list[str] = []

    class Fake(GenericFakeChatModel):
        def _generate(self, *args: Any, **kwargs: Any) -> Any:
            during.append(spinner.text())
            return super()._generate(*args, **kwargs)

    usage = {"input_tokens": 30, "output_tokens": 17, "total_tokens": 47}
    reply = AIMessage(content=REPLY, usage_metadata=usage)
    backend = make_backend(
        "langchain", chat_model=Fake(messages=iter([reply])), model="fake-1", structured="text"
    )
    with watching_calls(spinner):
        assert backend.complete([{"role": "user", "content": "go"}]).record.output_tokens == 17
    # the seconds are whatever the (shared, maybe busy) machine took: only their form is checked
    assert len(during) == 1
    assert re.fullmatch(r"model call 1: fake-1 \(langchain\) \d+ s, not streamed", during[0])
    drawn = out.getvalue()
    kept = r"model call 1: fake-1 \(langchain\) \d+ s, 17 tokens \(not streamed\)\n"
    # the line stays (then the cursor is shown again)
    assert re.search(kept + re.escape("\x1b[?25h") + r"\Z", drawn), drawn
    assert "0 tokens" not in drawn
