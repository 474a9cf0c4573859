"""The packaged Gemma 3 270M in ``transformers``, loaded once per test session (minutes on the
shared cores: the GGUF is dequantised). No cache is written: tests write only under tmp_path.
Without the ``train`` extra this fails loudly (CI installs it), it is never skipped."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.fixture(scope="session")
def gemma_base() -> tuple[Any, Any]:
    import torch

    from escagent.train.base_model import load_base

    torch.set_num_threads(1)
    return load_base(keep=False)
