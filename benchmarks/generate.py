"""Generator speed: verified levels per second (oracle solve with proven optimum, plus one
unsolvability proof per mechanic), and where the time goes.

Usage: .venv/bin/python benchmarks/generate.py [--mechanics false_wall,crate_button] [--size 12x12]
       [--count 100] [--seed 0] [--split train] [--workers 1]

Prints the wall time and the CPU time (load-independent) for ``--count`` verified levels, the
draws it took, what was dropped and why,
and the optimum's distribution. ``--workers N`` verifies draws in N processes (the levels are the
same for any N).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

from escagent.levels.generate import Spec, generate, parse_mechanics, parse_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mechanics", default="false_wall,crate_button")
    parser.add_argument("--size", default="12x12")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", default="train", choices=["train", "test"])
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    width, height = parse_size(args.size)
    spec = Spec(parse_mechanics(args.mechanics), width, height, split=args.split)
    started, cpu0 = time.perf_counter(), _cpu()
    report = generate(spec, args.count, args.seed, workers=args.workers)
    seconds, cpu = time.perf_counter() - started, _cpu() - cpu0
    steps = [lv.optimal_steps or 0 for lv in report.levels]
    load = os.getloadavg()[0]
    print(
        f"{args.mechanics} {args.size} split {args.split} seed {args.seed}, "
        f"{args.workers} worker(s)"
    )
    print(
        f"{len(report.levels)} verified levels in {seconds:.1f}s "
        f"({len(report.levels) / seconds:.1f} levels/s, {report.draws} draws, "
        f"{cpu:.1f}s of CPU, load average {load:.1f})"
    )
    for why, n in report.rejected.most_common():
        print(f"  dropped {n:4d}  {why}")
    if steps:
        print(
            f"proven optimal steps: min {min(steps)}, median {statistics.median(steps):.0f}, "
            f"max {max(steps)}"
        )


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the workers): the part of the time
    that does not depend on the machine's load."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


if __name__ == "__main__":
    main()
