"""The ``train`` extra is named in one place: the transformers backend and ``escagent train``
say the same thing about how to install it (issue 17 review: the hint was written twice)."""

from __future__ import annotations

import importlib.util
from typing import Any

import pytest

from escagent.backends import hf_models, transformers_hf
from escagent.train import base_model


def _without(monkeypatch: pytest.MonkeyPatch, missing: str) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any, **kwargs: Any) -> Any:
        return None if name == missing else real(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)


def test_training_and_the_backend_name_the_extra_the_same_way(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _without(monkeypatch, "peft")
    with pytest.raises(base_model.TrainUnavailable) as refused:
        base_model.require_train()
    assert str(refused.value) == f"{hf_models.install_hint('training')}; missing here: peft"
    usable, reason = transformers_hf.availability(adapter="x")
    assert not usable and reason == f"peft not installed; {hf_models.INSTALL_HINT}"
    for text in (str(refused.value), reason):
        assert "pip install -e '.[train]'" in text and "pip install 'escagent[train]'" in text
    assert base_model.REQUIRED == hf_models.EXTRA_MODULES
