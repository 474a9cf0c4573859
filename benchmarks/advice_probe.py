"""Is the advised option readable from the frozen layers' output? A linear probe on a run's cache.

A ``train fit`` run keeps the frozen layers' output of every example it trained on
(``RUN/lower``). This script fits a multinomial logistic regression (full batch, AdamW) from the
hidden state at the position that writes the chosen number's first digit to (a) the option the
prompt's ``[Safe experiment]`` section names and (b) the expert's choice, on the run's training
examples, and scores it on the run's held-out examples (other levels). A probe well above
"always 1" says the information the choice needs is already in the frozen layers' output at that
position, so what the adapter must learn is a readout, not a search of the prompt.

    nice -n 10 .venv/bin/python benchmarks/advice_probe.py --data data/d8.jsonl --run runs/advice
    # a cache of another split in the same folder (e.g. extended by a --top-layers 1 run):
    nice -n 10 .venv/bin/python benchmarks/advice_probe.py --data data/d8.jsonl --run runs/top1 \
        --split 17

Examples whose cache file is missing (a run that stopped before visiting them) are left out and
counted. Needs the ``train`` extra.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _features(items: list[Any], folder: Path, tag: str) -> tuple[Any, list[Any], int]:
    """(hidden states at the chosen number's position, the items they belong to, how many
    items have no cache file)."""
    import torch

    from escagent.train.stack import lower_file

    rows, kept, missing = [], [], 0
    for item in items:
        path = lower_file(folder, tag, item.key())
        if not path.is_file():
            missing += 1
            continue
        hidden = torch.load(path, weights_only=True)
        rows.append(hidden[len(item.prompt) + item.choice_at - 1])
        kept.append(item)
    if not rows:
        raise SystemExit(
            f"no cached example under {folder} with tag {tag}: wrong --run or --split?"
        )
    return torch.stack(rows), kept, missing


def _labels(items: list[Any]) -> tuple[list[int], list[int]]:
    """(the advised option, 0 where the advice names none; the expert's choice) per item."""
    return [item.advised or 0 for item in items], [item.choice for item in items]


def _probe(
    train: Any, y_train: list[int], held: Any, y_held: list[int], seed: int
) -> tuple[float, float]:
    import torch

    torch.manual_seed(seed)
    classes = max(y_train + y_held) + 1
    mean, scale = train.mean(0), train.std(0) + 1e-6
    x_train, x_held = (train - mean) / scale, (held - mean) / scale
    target = torch.tensor(y_train)
    layer = torch.nn.Linear(train.shape[1], classes)
    optimiser = torch.optim.AdamW(layer.parameters(), lr=1e-2, weight_decay=1e-2)
    for _ in range(300):
        optimiser.zero_grad()
        torch.nn.functional.cross_entropy(layer(x_train), target).backward()
        optimiser.step()
    with torch.no_grad():
        fit_rate = (layer(x_train).argmax(1) == target).float().mean().item()
        held_rate = (layer(x_held).argmax(1) == torch.tensor(y_held)).float().mean().item()
    return fit_rate, held_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, help="the run's training data (JSONL)")
    parser.add_argument(
        "--run", required=True, help="a train fit output folder (metrics.json, lower/)"
    )
    parser.add_argument(
        "--split", type=int, help="layers below the probed output (default: the run's)"
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", "-o", default="", help="also write the numbers as JSON")
    args = parser.parse_args()

    import torch

    from escagent.train.base_model import load_base
    from escagent.train.data import read_data
    from escagent.train.fit import FitConfig, prepare
    from escagent.train.stack import baselines, lower_tag

    torch.set_num_threads(args.threads)
    run = Path(args.run)
    config = FitConfig(**json.loads((run / "metrics.json").read_text(encoding="utf-8"))["config"])
    model, tokenizer = load_base()
    split = args.split or model.config.num_hidden_layers - config.top_layers
    _, examples = read_data(Path(args.data))
    train, held, _ = prepare(examples, tokenizer, config)
    tag = lower_tag(model.config.to_json_string(), split)
    x_train, kept_train, missing_train = _features(train, run / "lower", tag)
    x_held, kept_held, missing_held = _features(held, run / "lower", tag)
    advised_train, chosen_train = _labels(kept_train)
    advised_held, chosen_held = _labels(kept_held)
    n = len(kept_held)
    rates = baselines(kept_held, kept_train)
    report: dict[str, Any] = {
        "run": str(run),
        "split": split,
        "train_examples": len(kept_train),
        "heldout_examples": n,
        "missing": {"train": missing_train, "heldout": missing_held},
        "heldout_always_1": rates["always_1"],
        "heldout_follow_advice": rates["follow_advice"],
    }
    print(
        f"the output of the first {split} layers; {len(kept_train)} training and {n} held-out "
        f"decisions ({missing_train} + {missing_held} not cached, left out)"
    )
    always, follow = report["heldout_always_1"], report["heldout_follow_advice"]
    print(f"held out: always option 1 {always:.3f}, copying the advice {follow:.3f}")
    print("| probe target | training fit | held-out accuracy |")
    print("| --- | --- | --- |")
    for name, y_train, y_held in (
        ("the advised option", advised_train, advised_held),
        ("the expert's choice", chosen_train, chosen_held),
    ):
        fit_rate, held_rate = _probe(x_train, y_train, x_held, y_held, config.seed)
        report[name] = {"train": fit_rate, "heldout": held_rate}
        print(f"| {name} | {fit_rate:.3f} | {held_rate:.3f} |")
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
