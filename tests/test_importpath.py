"""``module:name`` import paths: one reader, one error message, for every registry that names
what it builds (agents, backends, engines, chat models, the level generator)."""

from __future__ import annotations

import pytest

from escagent.importpath import ImportPathError, import_object, split_path


def test_resolves_attributes_dotted_attributes_and_modules() -> None:
    from escagent.agents.oracle import OracleAgent

    assert import_object("escagent.agents.oracle:OracleAgent") is OracleAgent
    assert import_object("escagent.agents.oracle:OracleAgent.play") is OracleAgent.play
    module = import_object("escagent.agents.oracle", require_attr=False)
    assert module.OracleAgent is OracleAgent
    assert split_path("a.b:C.d") == ("a.b", "C.d")


@pytest.mark.parametrize(
    ("target", "message", "missing"),
    [
        ("OracleAgent", r"'OracleAgent' is not an import path \(no ':name'\)", None),
        (":OracleAgent", "is not an import path: expected 'package.module:name'", None),
        ("escagent..agents:X", "is not an import path", None),
        ("escagent.agents.oracle:Not-a-name", "is not an import path", None),
        (
            "escagent.agents.oracle:NoSuch",
            "'escagent.agents.oracle' has no attribute 'NoSuch'",
            None,
        ),
        (
            "escagent.agents.oracle:OracleAgent.nope",
            "'escagent.agents.oracle.OracleAgent' has no attribute 'nope'",
            None,
        ),
        ("no_such_pkg.sub:Thing", "module 'no_such_pkg.sub' does not import", "no_such_pkg"),
    ],
)
def test_every_failure_says_which_part_failed(
    target: str, message: str, missing: str | None
) -> None:
    with pytest.raises(ImportPathError, match=message) as caught:
        import_object(target)
    assert isinstance(caught.value, ValueError)
    assert caught.value.missing_module == missing


def test_the_registries_share_the_message() -> None:
    from escagent.agents.registry import UnknownAgent, resolve
    from escagent.backends.base import BackendUnavailable
    from escagent.backends.langchain import load_chat_model

    with pytest.raises(UnknownAgent, match=r"'escagent\.agents\.oracle' has no attribute 'Nope'"):
        resolve("escagent.agents.oracle:Nope", allow_import=True)
    with pytest.raises(BackendUnavailable, match="has no attribute 'Nope'"):
        load_chat_model("langchain_core.language_models.fake_chat_models:Nope")
