"""Env steps per second with random actions (resets included), per embodiment.

Usage: python benchmarks/env_throughput.py [--seconds 3] [--resolution 384]
Pins itself to one core when the OS allows it, as the targets are per core.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import xmagical


def steps_per_second(env_id: str, seconds: float, resolution: int) -> float:
    env = xmagical.make_env(*env_id.split(":"), resolution=resolution)
    env.action_space.seed(0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (4096, env.action_space.shape[0]))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions[:256]:
            _, _, term, trunc, _ = env.step(a.astype(np.float32))
            steps += 1
            if term or trunc:
                env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--resolution", type=int, default=384)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"{'embodiment':<12} {'State steps/s':>14} {f'Pixels@{args.resolution} steps/s':>22}")
    for emb in xmagical.EMBODIMENT_NAMES:
        state = steps_per_second(f"{emb}:state:allo:TestLayout", args.seconds, args.resolution)
        pixels = steps_per_second(f"{emb}:pixels:allo:TestLayout", args.seconds, args.resolution)
        print(f"{emb:<12} {state:>14,.0f} {pixels:>22,.0f}")


if __name__ == "__main__":
    main()
