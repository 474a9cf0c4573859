"""Which runs the embedded planner with a LoRA adapter faster here: llama.cpp (q4 base + GGUF LoRA)
or transformers (float32 base + peft)?

Usage: nice -n 10 .venv/bin/python benchmarks/lora_backends.py [--adapter planner|PEFT_DIR]
       [--level lvl_1] [--calls 3] [--threads 1]

Both backends answer the same real planner prompt (the first turn of a feedback episode under
``--actions choices --chunk 1`` on ``--level``, captured from the loop) with the same adapter,
greedy, ``max_tokens=96``; printed: load seconds, then median seconds per decision, tokens in/out
and whether the reply was valid. Without ``--adapter`` a random test adapter (r=8, all seven
projections) is made in a temporary folder: speed does not depend on the weights' values.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from escagent.agents import make_agent
from escagent.backends import Backend, CallOptions, ScriptedBackend, make_backend
from escagent.backends.adapters import CACHE_ENV


class _Capture(ScriptedBackend):
    """Answers option 1 and keeps the first prompt and reply class it was asked with."""

    def __init__(self) -> None:
        super().__init__(lambda _m, _s: {"choice": 1, "reasoning": ""}, model="capture")
        self.asked: tuple[Any, Any] | None = None

    def complete(self, messages: Any, schema: Any = None, options: Any = None) -> Any:
        if self.asked is None:
            self.asked = (messages, schema)
        return super().complete(messages, schema, options)


def planner_prompt(level: str) -> tuple[Any, Any]:
    capture = _Capture()
    agent = make_agent(
        "feedback", backend=capture, actions="choices", chunk=1, llm_calls=1, env_steps=300
    )
    agent.run(level, seed=0)
    assert capture.asked is not None
    return capture.asked


def random_adapter(folder: Path) -> Path:
    import peft
    import torch

    from escagent.backends.hf_models import fresh_copy, load_base
    from escagent.backends.lora_gguf import MODULE_TO_GGUF

    config = peft.LoraConfig(r=8, lora_alpha=16, target_modules=list(MODULE_TO_GGUF))
    torch.manual_seed(0)
    model = peft.get_peft_model(fresh_copy(load_base()), config)
    with torch.no_grad():
        for name, param in model.named_parameters():
            if "lora_B" in name:
                param.normal_(0.0, 0.02)
    model.save_pretrained(str(folder))
    return folder


def measure(backend: Backend, messages: Any, schema: Any, calls: int) -> None:
    options = CallOptions(max_tokens=96, retries=0)
    started = time.perf_counter()
    first = backend.complete(messages, schema, options)
    print(f"{backend.name}: first call (includes the load) {time.perf_counter() - started:.1f} s")
    seconds, valid = [], []
    for _ in range(calls):
        reply = backend.complete(messages, schema, options)
        seconds.append(reply.record.latency_s)
        valid.append(reply.ok)
    rec = first.record
    print(
        f"{backend.name}: median {statistics.median(seconds):.2f} s/decision over {calls} "
        f"(min {min(seconds):.2f}), {rec.input_tokens} in / {rec.output_tokens} out tokens, "
        f"valid {sum(valid)}/{calls} ({rec.error_kind or 'ok'})",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--adapter", default="", help="adapter name or peft directory")
    parser.add_argument("--level", default="lvl_1")
    parser.add_argument("--calls", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--backends", default="llamacpp,transformers")
    args = parser.parse_args()
    messages, schema = planner_prompt(args.level)
    with tempfile.TemporaryDirectory() as tmp:
        adapter = args.adapter or str(random_adapter(Path(tmp) / "random"))
        os.environ[CACHE_ENV] = tmp  # the GGUF conversion of a peft directory goes here
        for name in args.backends.split(","):
            backend = make_backend(name, adapter=adapter, n_threads=args.threads)
            measure(backend, messages, schema, args.calls)


if __name__ == "__main__":
    main()
