"""Environment speed: EscGridEnv versus a plain MiniGrid environment of the same size, one run.

Usage: .venv/bin/python benchmarks/env_speed.py [--steps 20000]

Reports steps/s under uniform random actions on lvl_1 and lvl_12, reset time, and the same for
MiniGrid's own EmptyEnv at 22 x 22 measured in the same process, as ratios (the machine is shared
and noisy, so only ratios from one run mean anything). Target: EscGridEnv's step is no slower than
MiniGrid's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from escagent.env import make
from minigrid.envs import EmptyEnv


def steps_per_second(env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    step = env.step
    started = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(int(a))
        if terminated or truncated:
            env.reset(seed=0)
    return len(actions) / (time.perf_counter() - started)


def reset_seconds(env, n: int = 200) -> float:
    started = time.perf_counter()
    for i in range(n):
        env.reset(seed=i)
    return (time.perf_counter() - started) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, size=args.steps)
    envs = {
        "EscGridEnv lvl_1": make("lvl_1", max_steps=10**9),
        "EscGridEnv lvl_12": make("lvl_12", max_steps=10**9),
        "MiniGrid EmptyEnv 22x22": EmptyEnv(size=22, max_steps=10**9),
    }
    # interleave repeats so a noisy neighbour affects all environments alike
    rates: dict[str, list[float]] = {name: [] for name in envs}
    resets: dict[str, float] = {}
    for _ in range(3):
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, actions))
    for name, env in envs.items():
        resets[name] = reset_seconds(env)
    base = max(rates["MiniGrid EmptyEnv 22x22"])
    base_reset = resets["MiniGrid EmptyEnv 22x22"]
    print(
        f"{'environment':26} {'steps/s':>10} {'x MiniGrid':>10} {'reset ms':>9} {'x MiniGrid':>10}"
    )
    for name in envs:
        best = max(rates[name])
        print(
            f"{name:26} {best:10.0f} {best / base:10.2f} {resets[name] * 1e3:9.3f} "
            f"{resets[name] / base_reset:10.2f}"
        )


if __name__ == "__main__":
    main()
