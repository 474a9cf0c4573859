"""Does the trained adapter pick the expert's option on decisions of levels it never trained on?

Usage: nice -n 10 .venv/bin/python benchmarks/trained_choices.py --data DATA.jsonl --run RUN
       [--adapter DIR] [--examples 24] [--seed 0] [--threads 2]

Takes the decisions of the run's held-out levels (``RUN/metrics.json`` ``heldout_levels``) from
the training-data file, ``--examples`` of them drawn with ``--seed`` (all prompt lengths), and asks
the base model and the base plus adapter (default ``RUN/adapter``) for the menu number under the
reply grammar (:func:`escagent.train.decide.choose`: greedy digits). Printed: how often each
agrees with the expert, with Wilson intervals, beside always-option-1 and the expected rate of a
uniform random choice; McNemar's exact test of tuned vs base on the same decisions. This measures
imitation on single decisions, not closed-loop success (``benchmarks/trained_planner.py``).
"""

from __future__ import annotations

import argparse
import json
import random
import time
from pathlib import Path

from escagent.backends.base import ChatMessage
from escagent.metrics.stats import mcnemar_paired, wilson
from escagent.train.base_model import load_base
from escagent.train.data import read_data
from escagent.train.decide import choose


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--adapter", type=Path, default=None)
    parser.add_argument("--examples", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()

    import torch
    from peft import PeftModel

    torch.set_num_threads(args.threads)
    held = set(json.loads((args.run / "metrics.json").read_text())["heldout_levels"])
    _, examples = read_data(args.data)
    pool = [e for e in examples if e.level in held]
    chosen = random.Random(args.seed).sample(pool, min(args.examples, len(pool)))
    model, tokenizer = load_base()
    tuned = PeftModel.from_pretrained(model, str(args.adapter or args.run / "adapter"))
    hits_tuned, hits_base, picks = [], [], []
    started = time.perf_counter()
    for example in chosen:
        messages = [ChatMessage.model_validate(m) for m in example.messages]
        pick = choose(tuned, tokenizer, messages, example.options)
        with tuned.disable_adapter():
            base = choose(tuned, tokenizer, messages, example.options)
        hits_tuned.append(pick == example.choice)
        hits_base.append(base == example.choice)
        picks.append((example.choice, pick, base, example.options))
    seconds = time.perf_counter() - started
    n = len(chosen)
    ones = sum(e.choice == 1 for e in chosen)
    random_rate = sum(1 / e.options for e in chosen) / n
    test = mcnemar_paired(hits_tuned, hits_base)
    print(f"{n} decisions of {len(held)} held-out levels ({len(pool)} in the pool)")
    print(f"tuned adapter  {wilson(sum(hits_tuned), n)}")
    print(f"base model     {wilson(sum(hits_base), n)}")
    print(f"always 1       {wilson(ones, n)}")
    print(f"uniform random {random_rate:.1%} expected")
    print(f"McNemar tuned vs base: only tuned {test.b}, only base {test.c}, p = {test.p_value:.3g}")
    print(
        f"tuned picks option 1 in {sum(p[1] == 1 for p in picks)}/{n}; {seconds / n:.1f} s/decision"
    )
    print("(expert, tuned, base, options):", picks)


if __name__ == "__main__":
    main()
