"""Learned-reward inference: frames/s at batch sizes 1, 8, 64, and the preprocessing
overhead over the bare encoder.

Usage: python benchmarks/reward_throughput.py [--presets cpu,cpu-small,paper] [--threads N]
       [--batches 1,8,64] [--seconds 2]

For each preset's encoder (random weights: speed does not depend on them) a
``RewardModel`` is called on uint8 frames at the dataset's render size (cpu: 112 px and
cpu-small: 96 px, the ``xirl collect --image-size`` datasets each is measured on; paper:
384 px, ``xirl collect``'s default), exactly as train-rl calls it. "encoder" times the forward
pass alone on frames already preprocessed; the overhead is the rest (resize,
uint8 -> float, the distance to the goal) as a share of the whole call.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
import torch

from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.encoder_runs import build_encoder
from xirl_core.models.embedder import Embedder
from xirl_core.preprocess import preprocess_frames
from xirl_core.reward.model import GoalDistanceReward

RENDER_SIZE = {"cpu": 112, "cpu-small": 96, "paper": 384}
ROUNDS = 3


def rate(fn: Callable[[], object], frames: int, seconds: float) -> float:
    """Frames per second of ``fn`` (which handles ``frames`` frames), after a warm-up."""
    fn()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fn()
        calls += 1
    return calls * frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--presets", default="cpu,cpu-small,paper")
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--batches", default="1,8,64")
    parser.add_argument("--seconds", type=float, default=1.0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} threads, CPU")
    print(
        f"{'preset':<9} {'encoder':<10} {'render':>6} {'input':>5} {'batch':>5} "
        f"{'reward frames/s':>15} {'encoder frames/s':>16} {'overhead':>8}"
    )
    rng = np.random.default_rng(0)
    for name in args.presets.split(","):
        config = resolve_layers(PretrainConfig, pretrain_preset(name))
        size = config.data.image_size
        embedder = Embedder(build_encoder(config.model), size)
        goal = np.zeros(embedder.embedding_dim, np.float32)
        reward = GoalDistanceReward(embedder, goal, 1.0, render_size=RENDER_SIZE[name])
        for batch in (int(b) for b in args.batches.split(",")):
            render = RENDER_SIZE[name]
            frames = rng.integers(0, 256, (batch, render, render, 3), dtype=np.uint8)
            ready = preprocess_frames(frames, size)
            full = bare = 0.0
            for _ in range(ROUNDS):  # alternated, best of each: a shared CPU is noisy
                full = max(full, rate(lambda f=frames, r=reward: r(f), batch, args.seconds))
                with torch.no_grad():
                    bare = max(
                        bare,
                        rate(lambda x=ready, e=embedder: e.fast_encoder(x), batch, args.seconds),
                    )
            overhead = 1.0 - full / bare
            print(
                f"{name:<9} {config.model.encoder:<10} {render:>4}px {size:>3}px {batch:>5} "
                f"{full:>15.1f} {bare:>16.1f} {100 * overhead:>7.1f}%",
                flush=True,
            )


if __name__ == "__main__":
    main()
