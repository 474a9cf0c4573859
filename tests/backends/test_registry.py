"""Backends by name: built-ins, entry-point plugins (a dist-info on sys.path), the CLI table."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from escagent.backends import (
    BUILTIN_BACKENDS,
    ScriptedBackend,
    check_backend,
    discover,
    make_backend,
)
from escagent.backends.langchain import LangChainBackend
from escagent.backends.llamacpp import LlamaCppBackend
from escagent.backends.ollama import OllamaBackend

PLUGIN = """
from escagent.backends import Backend, Generation


class EchoBackend(Backend):
    name = "echo"

    def __init__(self, model="echo-1"):
        self.model = model

    def _generate(self, messages, json_schema, options):
        return Generation(messages[-1].content, 1, 1)

    @staticmethod
    def availability(**options):
        return True, "echoes the last message"


class Broken:
    def __init__(self, **options):
        pass
"""


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Install a fake distribution 'escagent-echo' with two entry points, by a dist-info folder."""
    (tmp_path / "escagent_echo_plugin.py").write_text(PLUGIN)
    info = tmp_path / "escagent_echo-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: escagent-echo\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[escagent.backends]\n"
        "echo = escagent_echo_plugin:EchoBackend\n"
        "broken = escagent_echo_plugin:Broken\n"
        "missing = escagent_no_such_module:Thing\n"
        "scripted = escagent_echo_plugin:EchoBackend\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_builtins_are_listed_without_reinstall() -> None:
    found = discover()
    assert set(BUILTIN_BACKENDS) <= set(found)
    assert found["llamacpp"].origin == "built-in"


@pytest.mark.parametrize(
    ("name", "options", "cls"),
    [
        ("scripted", {"replies": ["x"]}, ScriptedBackend),
        ("ollama", {"model": "tiny:1b", "host": "http://127.0.0.1:9"}, OllamaBackend),
        ("llamacpp", {"n_threads": 1}, LlamaCppBackend),
        (
            "langchain",
            {
                "chat_model": "langchain_core.language_models.fake_chat_models:FakeListChatModel",
                "model_kwargs": {"responses": ["hi"]},
            },
            LangChainBackend,
        ),
    ],
)
def test_make_builtin(name: str, options: dict[str, object], cls: type) -> None:
    backend = make_backend(name, **options)
    assert isinstance(backend, cls) and backend.name == name


def test_unknown_name() -> None:
    with pytest.raises(ValueError, match=r"known backends: .*llamacpp"):
        make_backend("gpt-17")
    assert check_backend("gpt-17")[0] is False


def test_entry_point_plugin(plugin: Path) -> None:
    found = discover()
    assert found["echo"].source == "entry point"
    assert found["echo"].origin == "entry point (escagent-echo)"
    assert found["scripted"].origin == "built-in"  # a plugin cannot replace a built-in
    echo = make_backend("echo", model="e2")
    reply = echo.complete([{"role": "user", "content": "ping"}])
    assert reply.text == "ping" and reply.record.backend == "echo" and reply.record.model == "e2"
    assert check_backend("echo") == (True, "echoes the last message")
    with pytest.raises(TypeError, match="not a Backend"):
        make_backend("broken")
    usable, reason = check_backend("missing")
    assert not usable and "cannot import 'escagent_no_such_module:Thing'" in reason


def test_cli_table(plugin: Path) -> None:
    from escagent.cli import app

    result = CliRunner().invoke(
        app, ["backends", "list", "--ollama-host", "http://127.0.0.1:9"], env={"COLUMNS": "200"}
    )
    assert result.exit_code == 0, result.output
    lines = {line.split("│")[1].strip(): line for line in result.output.splitlines() if "│" in line}
    assert "llamacpp (default)" in lines and "yes" in lines["llamacpp (default)"]
    assert "no" in lines["ollama"] and "ollama serve" in lines["ollama"]
    assert "entry point (escagent-echo)" in lines["echo"] and "yes" in lines["echo"]
    assert "no" in lines["missing"]
