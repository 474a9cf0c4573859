"""How much faster is a training step with the last layer run at the reply positions only?

``Stack.top_logits`` runs the last decoder layer's queries, attention output and feed-forward at
the reply positions only (its keys and values at every position); ``Stack.top_logits_full`` runs
every position through it. Both give the same logits and gradients (tests/train/test_stack.py).
This script times one training step (reply-token loss forward and backward, a LoRA of the run's
settings whose B is not zero) both ways on the same batches of a run's own training decisions,
the two ways alternating, and prints seconds per step and their ratio, measured in one run:

    nice -n 10 .venv/bin/python benchmarks/top_layer_speed.py --data data/d8.jsonl \
        --run runs/top1 --steps 3

The batches are the run's first ``--steps`` ones (its schedule); their frozen-layer outputs come
from ``RUN/lower`` (computed and kept there if missing). Needs the ``train`` extra.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

from cli_options import add_out, parse


def _step(stack: Any, method: Any, cache: Any, items: list[Any], weight: float) -> float:
    """Seconds of one forward and backward pass of the batch's reply-token loss."""
    from escagent.train import stack as stack_module

    started = time.perf_counter()
    original = stack.top_logits
    stack.top_logits = method  # batch_loss calls stack.top_logits
    try:
        loss, _, _, _ = stack_module.batch_loss(stack, cache, items, weight)
        loss.backward()
    finally:
        stack.top_logits = original
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, help="the run's training data (JSONL)")
    parser.add_argument("--run", required=True, help="a train fit output folder (metrics.json)")
    parser.add_argument("--steps", type=int, default=3, help="batches timed each way")
    parser.add_argument("--threads", type=int, default=2)
    add_out(parser)
    args = parse(parser)

    import torch
    from peft import LoraConfig, get_peft_model

    from escagent.train.base_model import load_base
    from escagent.train.data import read_data
    from escagent.train.examples import step_batches
    from escagent.train.fit import FitConfig, prepare
    from escagent.train.stack import LowerCache, Stack

    torch.set_num_threads(args.threads)
    run = Path(args.run)
    config = FitConfig(**json.loads((run / "metrics.json").read_text(encoding="utf-8"))["config"])
    model, tokenizer = load_base()
    _, examples = read_data(Path(args.data))
    train, _, _ = prepare(examples, tokenizer, config)
    layers = model.config.num_hidden_layers
    lora = LoraConfig(
        r=config.rank,
        lora_alpha=config.alpha,
        target_modules=list(config.targets),
        layers_to_transform=list(range(layers - config.top_layers, layers)),
    )
    peft_model = get_peft_model(model, lora)
    with torch.no_grad():
        for name, param in peft_model.named_parameters():
            if "lora_B" in name:
                param.normal_(0, 0.02)
    stack = Stack(peft_model.base_model.model, config.top_layers)
    cache = LowerCache(run / "lower", stack, model.config.to_json_string())
    plan = step_batches(train, config.batch, args.steps, config.seed, config.grouping)
    times: dict[str, list[float]] = {"reply positions only": [], "every position": []}
    tokens = []
    for batch in plan:
        items = [train[i] for i in batch]
        for item in items:
            cache.get(item)  # outside the clock: both ways read the same cached outputs
        tokens.append(sum(item.length for item in items) / len(items))
        ways = [
            ("reply positions only", stack.top_logits),
            ("every position", stack.top_logits_full),
        ]
        if len(tokens) % 2 == 0:
            ways.reverse()
        for name, method in ways:
            times[name].append(_step(stack, method, cache, items, config.choice_weight))
            peft_model.zero_grad()
    fast = statistics.median(times["reply positions only"])
    full = statistics.median(times["every position"])
    print(
        f"{len(plan)} steps of {config.batch} decisions (mean {statistics.mean(tokens):.0f} "
        f"tokens), top {config.top_layers} layer(s), {args.threads} thread(s)"
    )
    print("| last layer at | s/step (median) | steps |")
    print("| --- | --- | --- |")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.2f} | {len(values)} |")
    print(f"ratio every position / reply only: {full / fast:.2f}x")
    if args.out:
        report = {"run": str(run), "times": times, "ratio": full / fast, "mean_tokens": tokens}
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
