"""Seconds per pretraining iteration of the small CNN (TCC), per image size.

Usage: python benchmarks/pretrain_speed.py [--sizes 64,96] [--iters 10] [--threads N]
       [--batch 4] [--frames 32] [--width 32] [--no-augment]

Synthetic videos of 60 frames (so every batch keeps T frames), the default config
otherwise: batch drawing, per-video augmentation, forward and backward of all B*T
frames, an Adam step. Prints the total and the share spent on the batch (sampling,
gathering and augmenting) versus the model step.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.frame_cache import CachedVideo, FrameCache
from xirl_core.data.samplers import make_frame_sampler
from xirl_core.train.batches import BatchSource
from xirl_core.train.factory import (
    build_algorithm,
    build_augment,
    build_encoder,
    build_optimizer,
)


def synthetic_cache(size: int, videos: int = 12, frames: int = 60) -> FrameCache:
    rng = np.random.default_rng(0)
    items = tuple(
        CachedVideo(
            frames=rng.integers(0, 256, (frames, size, size, 3), dtype=np.uint8),
            embodiment="gripper",
            split="train",
            video_id=str(i),
        )
        for i in range(videos)
    )
    return FrameCache(videos=items, size=size, split="train", embodiments=("gripper",))


def seconds_per_iter(config: PretrainConfig, iters: int, warmup: int = 2) -> tuple[float, float]:
    """(s/iter in total, s/iter drawing and augmenting the batch)."""
    device = torch.device("cpu")
    algo = build_algorithm(config)
    torch.manual_seed(0)
    encoder = build_encoder(config.model).train()
    opt = build_optimizer(encoder.parameters(), config.optim)
    source = BatchSource(
        synthetic_cache(config.data.image_size),
        make_frame_sampler(algo.frame_sampler),
        config.data.videos_per_batch,
        config.data.frames_per_video,
        build_augment(config.augment),
        seed=0,
    )
    data_time = 0.0
    for i in range(warmup + iters):
        if i == warmup:
            start, data_time = time.perf_counter(), 0.0
        t0 = time.perf_counter()
        batch = source.next(device)
        data_time += time.perf_counter() - t0
        loss = algo.compute_loss(encoder, batch)["loss"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return (time.perf_counter() - start) / iters, data_time / iters


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", default="64,96")
    parser.add_argument("--iters", type=int, default=10)
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--width", type=int, default=32)
    parser.add_argument("--no-augment", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} threads, B={args.batch}, T={args.frames}")
    print(f"{'image':>6} {'s/iter':>8} {'batch+aug':>10} {'model':>8}")
    for size in (int(s) for s in args.sizes.split(",")):
        config = PretrainConfig.model_validate(
            {
                "data": {
                    "image_size": size,
                    "videos_per_batch": args.batch,
                    "frames_per_video": args.frames,
                },
                "model": {"width": args.width},
                "augment": {"enabled": not args.no_augment},
            }
        )
        total, data = seconds_per_iter(config, args.iters)
        print(f"{size:>4}px {total:>8.3f} {data:>10.3f} {total - data:>8.3f}")


if __name__ == "__main__":
    main()
