"""Shared test fixtures. The thesis' reference material is vendored in tests/data/reference."""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from tests import reference as vendored

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"


@pytest.fixture(autouse=True)
def _no_user_memory_db(monkeypatch: pytest.MonkeyPatch) -> None:
    """Agents without a memory_db use $ESCAGENT_MEMORY_DB when it is set: no test may read or
    write the developer's file (tests that want the variable set it themselves)."""
    monkeypatch.delenv("ESCAGENT_MEMORY_DB", raising=False)


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the thesis' reference files, unpacked from the vendored copy."""
    return vendored.unpack(tmp_path_factory.mktemp("reference"))


@pytest.fixture
def load_benchmark(monkeypatch: pytest.MonkeyPatch) -> Callable[[str], ModuleType]:
    """Loads ``benchmarks/NAME.py`` by path (the folder is no package and stays off sys.path
    after the test); while the test runs, the scripts' own sibling imports (``cli_options``,
    ``sweep_table``) resolve."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))

    def load(name: str) -> ModuleType:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load


def load_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def gemma_base() -> tuple[Any, Any]:
    """(model, tokenizer) of the packaged Gemma 3 270M in transformers (float32), loaded once per
    test session (minutes on the shared cores: the GGUF is dequantised) and shared by the
    training tests and the transformers backend's. No cache is written: tests write only under
    tmp_path. Without the ``train`` extra this fails loudly (CI installs it), it is never skipped.
    """
    import torch

    from escagent.backends.hf_models import register_base
    from escagent.train.base_model import load_base

    torch.set_num_threads(1)
    model, tokenizer = load_base(keep=False)
    register_base(model, tokenizer)
    return model, tokenizer
