"""Several adapters scored on the same held-out decisions, fast, from cached frozen-layer passes.

Usage: nice -n 10 .venv/bin/python benchmarks/heldout_choices.py --data DATA.jsonl --cache DIR
       --adapter planner --adapter runs/other/adapter [--adapter none] [--conditions discovered]
       [--max-tokens 2300] [--max-examples 700] [--examples 96] [--seed 0] [--heldout 0.15]

The held-out decisions are the ones ``escagent train fit`` would hold out of DATA with the same
split settings (:func:`escagent.train.fit.prepare`: whole levels, from the seed), so a run on
DATA and adapters trained on other data files are compared on levels none of them saw, e.g. the
shipped adapter against a new run. Each adapter's number is the one grammar-greedy decoding
writes, teacher forced (as ``metrics.json`` reports it), from the top layers run on the frozen
layers' outputs kept in ``--cache`` (a run's ``OUT/lower`` folder is reused as it is; missing
entries are computed and added, several seconds each). Printed per adapter: agreement with the
expert with a Wilson interval, how often it answers 1, and McNemar's exact test against the first
``--adapter`` on the same decisions; beside them always option 1, uniform random (expected) and
copying the advice. This is imitation on single decisions; closed-loop success is
``benchmarks/trained_planner.py``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from escagent.metrics.stats import mcnemar_paired, wilson


def parser() -> argparse.ArgumentParser:
    """The benchmark's options (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, required=True, help="a file of escagent train data")
    p.add_argument("--cache", type=Path, required=True, help="frozen-layer cache folder")
    p.add_argument(
        "--adapter",
        action="append",
        required=True,
        help="a shipped adapter's name, a peft folder, or none (the base); repeat the option",
    )
    p.add_argument("--conditions", default="discovered", help="comma-separated data conditions")
    p.add_argument("--max-tokens", type=int, default=2300)
    p.add_argument("--max-examples", type=int, default=700)
    p.add_argument("--examples", type=int, default=96, help="held-out decisions scored")
    p.add_argument("--heldout", type=float, default=0.15, help="fraction of levels held out")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    return p


def _folder(adapter: str) -> Path | None:
    """The peft folder of ``adapter`` (None for the base model)."""
    from escagent.backends.adapters import NO_ADAPTER, peft_dir

    return None if adapter in NO_ADAPTER else peft_dir(adapter)


def _top_layers(folder: Path | None, layers: int) -> int:
    """How many top layers the adapter adapts (1 for the base: the cheapest split)."""
    import json

    from escagent.backends.lora_gguf import CONFIG_FILE

    if folder is None:
        return 1
    config = json.loads((folder / CONFIG_FILE).read_text(encoding="utf-8"))
    return layers - min(config["layers_to_transform"])


def main() -> None:
    args = parser().parse_args()
    import torch
    from peft import PeftModel

    from escagent.train.base_model import load_base
    from escagent.train.data import read_data
    from escagent.train.examples import digit_ids, end_ids
    from escagent.train.fit import FitConfig, prepare
    from escagent.train.stack import LowerCache, Stack, baselines, scored

    torch.set_num_threads(args.threads)
    config = FitConfig(
        max_tokens=args.max_tokens,
        max_examples=args.max_examples,
        eval_examples=args.examples,
        heldout=args.heldout,
        seed=args.seed,
        conditions=tuple(c for c in args.conditions.split(",") if c),
    )
    model, tokenizer = load_base()
    _, examples = read_data(args.data)
    train, held, levels = prepare(examples, tokenizer, config)
    rates = baselines(held, train)
    digits, ends = digit_ids(tokenizer), end_ids(tokenizer)
    n = len(held)
    print(f"{n} held-out decisions of {len(levels)} levels of {args.data}")
    print(f"| adapter | agrees with the expert | picks 1 | vs {args.adapter[0]} (McNemar) |")
    print("| --- | --- | --- | --- |")
    first: list[bool] | None = None
    for name in args.adapter:
        folder = _folder(name)
        tuned = PeftModel.from_pretrained(model, str(folder)) if folder is not None else None
        try:
            body = tuned.base_model.model if tuned is not None else model
            stack = Stack(body, _top_layers(folder, model.config.num_hidden_layers))
            cache = LowerCache(args.cache, stack, model.config.to_json_string())
            chosen, _ = scored(stack, cache, held, digits, ends, 8)
        finally:
            if tuned is not None:
                tuned.unload()
        hits = [c == e.choice for c, e in zip(chosen, held, strict=True)]
        versus = "-"
        if first is None:
            first = hits
        else:
            test = mcnemar_paired(hits, first)
            versus = f"{test.b}-{test.c}, p = {test.p_value:.2g}"
        ones = sum(c == 1 for c in chosen)
        print(f"| {name} | {wilson(sum(hits), n)} | {ones}/{n} | {versus} |", flush=True)
    print(
        f"always option 1 {rates['always_1']:.3f}, uniform random {rates['uniform_random']:.3f} "
        f"(expected), copying the advice {rates['follow_advice']:.3f} (it names an option on "
        f"{rates['advice_named']:.0%})"
    )


if __name__ == "__main__":
    main()
