"""SAC throughput: updates/s, collection steps/s, and env steps/s of the whole loop.

Usage: python benchmarks/sac_speed.py [--seconds 5] [--threads 1] [--device cpu]
       [--loop-steps 6000] [--skip-paper]

Rows:
- ``updates/s``: SAC updates on a filled buffer (48-dim obs, 2-dim actions), for the CPU
  default (2 x 256, batch 256) and the paper's networks (2 x 1024, batch 1024).
- ``collect``: env steps/s of the collector alone (8 envs, random actions), with the env
  reward and with a fake learned reward (renders every s_{t+1} at 64 px, then one
  call per step of all envs; the model itself costs ~nothing).
- ``loop``: env steps/s of ``train_sac`` after its seed steps (CPU default, 8 envs,
  1 update per transition), from the wall times in metrics.jsonl.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from xirl_core.config.rl import RLConfig
from xirl_core.rl import (
    Collector,
    EnvBatch,
    ReplayBuffer,
    make_reward_source,
    make_rl_env,
    read_metrics,
    resolve_device,
    train_sac,
)
from xirl_core.rl.sac import SAC

OBS_DIM, ACTION_DIM = 48, 2


class MeanRedReward:
    """A stand-in reward model: the mean red value of each frame."""

    def __init__(self, render_size: int) -> None:
        self.render_size = render_size

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        return frames[..., 0].mean(axis=(1, 2)).astype(np.float32) / 255.0


def updates_per_second(hidden: int, batch: int, seconds: float, device: torch.device) -> float:
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(20_000, OBS_DIM, ACTION_DIM)
    n = buf.capacity
    buf.add(
        rng.standard_normal((n, OBS_DIM)),
        rng.uniform(-1, 1, (n, ACTION_DIM)),
        rng.uniform(0, 1, n),
        rng.standard_normal((n, OBS_DIM)),
        np.zeros(n),
    )
    agent = SAC(OBS_DIM, ACTION_DIM, hidden_sizes=[hidden, hidden], device=device)
    for _ in range(5):  # warm-up: allocator, kernels
        agent.update(buf.sample(batch, rng))
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(10):
            agent.update(buf.sample(batch, rng))
        count += 10
    if device.type == "cuda":
        torch.cuda.synchronize()
    return count / (time.perf_counter() - start)


def collect_steps_per_second(kind: str, seconds: float, num_envs: int = 8) -> float:
    model = MeanRedReward(64) if kind != "env" else None
    source = make_reward_source(kind, model)
    envs = EnvBatch([make_rl_env("mediumstick", reward=source) for _ in range(num_envs)])
    collector = Collector(envs, source)
    collector.reset(list(range(num_envs)))
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        collector.step(rng.uniform(-1, 1, (num_envs, ACTION_DIM)).astype(np.float32))
        steps += num_envs
    return steps / (time.perf_counter() - start)


def loop_steps_per_second(steps: int, device: str, threads: int) -> float:
    seed_steps = 1000
    config = RLConfig(
        embodiment="mediumstick",
        reward="env",
        steps=steps,
        seed_steps=seed_steps,
        log_every=1000,
        eval_every=10 * steps,
        eval_episodes=1,
        checkpoint_every=10 * steps,
        device=device,
        torch_threads=threads,
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = train_sac(config, Path(tmp) / "run")
        records = [r for r in read_metrics(out / "metrics.jsonl") if "train/updates" in r]
    first = next(r for r in records if r["step"] >= seed_steps)
    last = records[-1]
    return (last["step"] - first["step"]) / (last["wall_time"] - first["wall_time"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--threads", type=int, default=1, help="torch threads; 0 = default")
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda", "auto"])
    parser.add_argument("--loop-steps", type=int, default=6000)
    parser.add_argument("--skip-paper", action="store_true")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    print(f"device {device}, torch threads {torch.get_num_threads()}")
    settings = [("cpu default 2x256 batch 256", 256, 256)]
    if not args.skip_paper:
        settings.append(("paper 2x1024 batch 1024", 1024, 1024))
    for name, hidden, batch in settings:
        rate = updates_per_second(hidden, batch, args.seconds, device)
        print(f"updates/s  {name:<30} {rate:>9,.0f}")
    for kind in ("env", "learned"):
        rate = collect_steps_per_second(kind, args.seconds)
        label = "env reward" if kind == "env" else "learned reward (64 px renders)"
        print(f"collect    {label:<30} {rate:>9,.0f} env steps/s (8 envs, random actions)")
    rate = loop_steps_per_second(args.loop_steps, args.device, args.threads)
    print(f"loop       {'train_sac cpu default':<30} {rate:>9,.0f} env steps/s (1 update each)")


if __name__ == "__main__":
    main()
