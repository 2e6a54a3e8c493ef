"""Seconds per pretraining iteration and frames/s, split into data and compute.

Usage: python benchmarks/pretrain_throughput.py [--presets paper,cpu,cpu-small] [--iters 5]
       [--algo tcc|tcn|lifs|goal-classifier] [--threads N]
       [--precision auto|fp32|bf16] [--channels-last on|off|both] [--set key=value ...]

Each preset's config exactly as ``xirl pretrain --preset NAME`` resolves it, on
synthetic videos long enough that every batch keeps T frames (a real dataset with
short videos gives smaller batches, so this is the worst case). One iteration is what
the trainer does: draw a batch (videos, frames, per-video augmentation) -- "data" --
then the forward of all B*T frames, the loss, backward and an Adam step -- "compute".
"data" is split into "load" (choosing videos and frames, gathering them from the frame
cache, uint8 -> float) and "augment".
The trainer's own metrics carry the same split (``train/data_share``).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from xirl_core.algos.base import VideoBatch
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.data.frame_cache import CachedVideo, FrameCache
from xirl_core.data.samplers import make_frame_sampler, sample_videos
from xirl_core.encoder_runs import build_encoder
from xirl_core.models.precision import FastEncoder, resolve_precision
from xirl_core.pretrain.batches import BatchSource, gather_batch
from xirl_core.pretrain.factory import build_algorithm, build_augment, build_optimizer


def synthetic_cache(size: int, frames: int, videos: int = 8) -> FrameCache:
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


def measure(config: PretrainConfig, iters: int, warmup: int = 2) -> tuple[float, float, float]:
    """(s/iter in total, s/iter loading the batch's frames, s/iter augmenting them)."""
    device = torch.device("cpu")
    algo = build_algorithm(config)
    torch.manual_seed(0)
    encoder = build_encoder(config.model).train()
    algo.setup(encoder)  # an algorithm's own modules (the LIFS decoder), trained alongside
    precision = resolve_precision(config.train.precision, device)
    forward = FastEncoder(encoder, precision, config.train.channels_last)
    opt = build_optimizer([*encoder.parameters(), *algo.modules.parameters()], config.optim)
    data = config.data
    source = BatchSource(
        synthetic_cache(data.image_size, 2 * data.frames_per_video),
        make_frame_sampler(algo.frame_sampler),
        data.videos_per_batch,
        data.frames_per_video,
        build_augment(config.augment),
        seed=0,
    )
    load_time = aug_time = 0.0
    for i in range(warmup + iters):
        if i == warmup:
            start, load_time, aug_time = time.perf_counter(), 0.0, 0.0
        t0 = time.perf_counter()
        # BatchSource.next, timed in its two halves: videos, frames and gathering...
        videos = sample_videos(len(source.cache), source.videos_per_batch, source.rng)
        idxs = source.sampler.sample(
            source.cache.num_frames[videos], source.frames_per_video, source.rng
        )
        plain = gather_batch(source.cache, videos, idxs, device)
        t1 = time.perf_counter()
        # ... then the per-video augmentation.
        frames = source.augment.batch(plain.frames, source.gen)
        batch = VideoBatch(frames, plain.frame_idxs, plain.num_frames)
        t2 = time.perf_counter()
        load_time += t1 - t0
        aug_time += t2 - t1
        loss = algo.compute_loss(forward, batch)["loss"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return (time.perf_counter() - start) / iters, load_time / iters, aug_time / iters


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--presets", default="paper,cpu,cpu-small")
    parser.add_argument("--algo", default="tcc", help="A pretraining algorithm (its presets).")
    parser.add_argument("--iters", type=int, default=5)
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--precision", default=None, choices=["auto", "fp32", "bf16", "both"])
    parser.add_argument("--channels-last", default=None, choices=["on", "off", "both"])
    parser.add_argument("--set", dest="sets", action="append", default=[])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} threads, {args.iters} timed iterations")
    print(
        f"{'preset':<9} {'encoder':<10} {'px':>4} {'BxT':>6} {'precision':>9} {'ch-last':>7} "
        f"{'s/iter':>7} {'load':>6} {'augment':>7} {'compute':>8} {'data %':>6} {'frames/s':>9}"
    )
    precisions = ["fp32", "bf16"] if args.precision == "both" else [args.precision]
    layouts = {"on": [True], "off": [False], "both": [True, False], None: [None]}
    for name in args.presets.split(","):
        for precision in precisions:
            for channels_last in layouts[args.channels_last]:
                train = {
                    k: v
                    for k, v in (("precision", precision), ("channels_last", channels_last))
                    if v is not None
                }
                config = resolve_layers(
                    PretrainConfig,
                    pretrain_preset(name, args.algo),
                    {"train": train},
                    sets=args.sets,
                )
                total, load, aug = measure(config, args.iters)
                data = load + aug
                d, m = config.data, config.model
                frames = d.videos_per_batch * d.frames_per_video
                shown = resolve_precision(config.train.precision, torch.device("cpu"))
                print(
                    f"{name:<9} {m.encoder:<10} {d.image_size:>4} "
                    f"{d.videos_per_batch}x{d.frames_per_video:<4} {shown:>9} "
                    f"{'on' if config.train.channels_last else 'off':>7} {total:>7.3f} "
                    f"{load:>6.3f} {aug:>7.3f} {total - data:>8.3f} {100 * data / total:>5.1f}% "
                    f"{frames / total:>9.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
