"""Without the optional extra ``rl`` the commands say how to install it."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

import escagent.rl
from escagent.cli import app
from escagent.rl import INSTALL_HINT, RLUnavailable, require_rl


@pytest.mark.parametrize("command", [["rl", "train"], ["rl", "eval"]])
def test_commands_print_the_install_hint(
    monkeypatch: pytest.MonkeyPatch, command: list[str]
) -> None:
    monkeypatch.setattr(escagent.rl, "rl_available", lambda: False)
    result = CliRunner().invoke(app, command)
    assert result.exit_code == 2
    assert "pip install -e '.[rl]'" in result.output and "Traceback" not in result.output


def test_require_rl_raises_with_the_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(escagent.rl, "rl_available", lambda: False)
    with pytest.raises(RLUnavailable, match="optional extra 'rl'"):
        require_rl()
    assert "stable-baselines3" in INSTALL_HINT
