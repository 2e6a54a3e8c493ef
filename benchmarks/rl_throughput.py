"""SAC throughput: updates/s on a filled buffer, and env steps/s of the whole
``train_sac`` loop, for the cpu, cpu-small and paper presets.

Usage: python benchmarks/rl_throughput.py [--seconds 5] [--loop-seconds 15]
       [--threads 1] [--skip-paper]

Rows:
- ``update``: SAC updates on a filled buffer (48-dim obs, 2-dim actions, the preset's
  networks and batch; cpu and cpu-small 2 x 256 / 256, paper 2 x 1024 / 1024), in fp32
  and in bf16 (``SACConfig.precision``), each the best of five windows of
  ``--seconds / 5``.
- ``loop``: env steps/s of ``train_sac`` after its seed steps (mediumstick, 8 envs, the
  preset's SAC and updates per transition: 1 for cpu and paper, 0.5 for cpu-small; no
  evaluation or checkpoint in the measured span, which lasts ``--loop-seconds``): env
  step, render, reward, updates, all of it. Rewards: ``env`` (no render), and
  ``learned`` from the preset's pretraining encoder with random weights (its speed does
  not depend on them) and a zero goal, built as ``load_reward`` builds it: cpu's
  ResNet-18 at 112 px on 112 px renders (the ``xirl collect --image-size 112`` datasets
  of its experiments), cpu-small's small CNN at 64 px on 96 px renders, paper's
  ResNet-18 at 112 px on 384 px renders (``xirl collect``'s default). The rows marked
  ``bf16 encoder`` run the ResNet-18 under ``FastEncoder(..., "bf16",
  channels_last=True)``, which ``load_reward`` does not do: what the reward would cost
  if it did.

Each rate is also given per second of this process's CPU time ("cpu"): on a shared
machine the wall-clock rate falls when other processes take the cores, the CPU-time
rate much less, so it says what an idle core would do. The machine is shared and
noisy: repeat a run and read the best figures.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from reward_throughput import RENDER_SIZE  # the datasets' frame sizes, one table

from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.config.rl import SACConfig, rl_preset
from xirl_core.encoder_runs import build_encoder
from xirl_core.models.embedder import Embedder
from xirl_core.models.precision import FastEncoder, cpu_has_bf16_units
from xirl_core.reward.model import GoalDistanceReward
from xirl_core.rl import ReplayBuffer, make_agent, resolve_device, train_sac

OBS_DIM, ACTION_DIM = 48, 2  # mediumstick: 3 stacked 16-dim states
EMBODIMENT = "mediumstick"
WARMUP_STEPS = 32  # env steps after the seed steps left out of the loop's rate


# -- updates/s ---------------------------------------------------------------------------
def update_rate(sac: SACConfig, seconds: float, windows: int = 5) -> tuple[float, float]:
    """(updates per wall second, updates per CPU second), the best of ``windows``."""
    rng = np.random.default_rng(0)
    n = 20_000
    buf = ReplayBuffer(n, OBS_DIM, ACTION_DIM)
    buf.add(
        rng.standard_normal((n, OBS_DIM)),
        rng.uniform(-1, 1, (n, ACTION_DIM)),
        rng.uniform(0, 1, n),
        rng.standard_normal((n, OBS_DIM)),
        np.zeros(n),
    )
    agent = make_agent(sac, OBS_DIM, ACTION_DIM, resolve_device("cpu"))
    for _ in range(3):  # warm-up: allocator, oneDNN kernels
        agent.update(buf.sample(sac.batch_size, rng))
    best_wall = best_cpu = 0.0
    for _ in range(windows):
        count, wall, cpu = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - wall < seconds / windows or count < 2:
            agent.update(buf.sample(sac.batch_size, rng))
            count += 1
        best_wall = max(best_wall, count / (time.perf_counter() - wall))
        best_cpu = max(best_cpu, count / max(time.process_time() - cpu, 1e-9))
    return best_wall, best_cpu


# -- the whole loop ----------------------------------------------------------------------
@dataclass
class LoopCase:
    preset: str
    precision: str
    reward: str  # "env" or a label of the learned reward's encoder
    model: GoalDistanceReward | None = None


class _Enough(Exception):
    """Raised from on_log to end a train_sac run once the measured span is long enough."""


def encoder_config(preset: str) -> PretrainConfig:
    """The pretraining preset's config, whose encoder the learned reward runs."""
    return resolve_layers(PretrainConfig, pretrain_preset(preset))


def reward_model(preset: str, bf16_encoder: bool = False) -> GoalDistanceReward:
    """The pretraining preset's encoder (random weights), a zero goal, as load_reward."""
    config = encoder_config(preset)
    encoder = build_encoder(config.model)
    if bf16_encoder:
        encoder = FastEncoder(encoder, "bf16", channels_last=True)
    embedder = Embedder(encoder, config.data.image_size)
    goal = np.zeros(embedder.embedding_dim, np.float32)
    return GoalDistanceReward(embedder, goal, 1.0, render_size=RENDER_SIZE[preset])


def loop_rate(case: LoopCase, seconds: float, threads: int) -> tuple[float, float]:
    """(env steps per wall second, per CPU second) of train_sac after its seed steps."""
    sac = rl_preset(case.preset, EMBODIMENT).sac
    seed_steps = min(sac.batch_size, 256)  # sampling is with replacement
    config = rl_preset(
        case.preset,
        EMBODIMENT,
        reward="env" if case.model is None else "learned",
        steps=10_000_000,  # ended by _Enough, well before
        seed_steps=seed_steps,
        log_every=8,
        eval_every=10**9,
        eval_episodes=1,
        checkpoint_every=10**9,
        device="cpu",
        torch_threads=threads,
        sac={**sac.to_dict(), "precision": case.precision},
    )
    marks: list[tuple[int, float, float]] = []
    start = seed_steps + WARMUP_STEPS

    def on_log(record: dict) -> None:
        if "train/updates" not in record or record["step"] < start:
            return
        marks.append((record["step"], time.perf_counter(), time.process_time()))
        if marks[-1][1] - marks[0][1] >= seconds and len(marks) >= 3:
            raise _Enough

    with tempfile.TemporaryDirectory() as tmp:
        try:
            train_sac(config, Path(tmp) / "run", reward_model=case.model, on_log=on_log)
        except _Enough:
            pass
    (s0, w0, c0), (s1, w1, c1) = marks[0], marks[-1]
    return (s1 - s0) / (w1 - w0), (s1 - s0) / max(c1 - c0, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=5.0, help="per update-rate row")
    parser.add_argument("--loop-seconds", type=float, default=15.0, help="per loop row")
    parser.add_argument("--threads", type=int, default=1, help="torch threads; 0 = default")
    parser.add_argument("--skip-paper", action="store_true")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    presets = ["cpu", "cpu-small"] + ([] if args.skip_paper else ["paper"])
    load = os.getloadavg()[0]
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), CPU "
        f"(bf16 units: {'yes' if cpu_has_bf16_units() else 'no'}), "
        f"{os.cpu_count()} cores, load average {load:.1f} at start"
    )
    columns = (
        f"{'row':<6} {'preset':<9} {'precision':<9} {'reward':<38} {'per s':>8} {'per cpu s':>9}"
    )
    print(columns)
    print("-" * len(columns))

    def show(row: str, case: tuple[str, str, str], rate: tuple[float, float], unit: str) -> None:
        preset, precision, reward = case
        line = f"{row:<6} {preset:<9} {precision:<9} {reward:<38} {rate[0]:>8.1f} {rate[1]:>9.1f}"
        print(f"{line}  {unit}", flush=True)

    for preset in (p for p in presets if p != "cpu-small"):  # cpu's networks
        for precision in ("fp32", "bf16"):
            sac = rl_preset(preset, EMBODIMENT).sac.model_copy(update={"precision": precision})
            rate = update_rate(sac, args.seconds)
            show("update", (preset, precision, "-"), rate, "updates")
    for preset in presets:
        config = encoder_config(preset)
        model, data = config.model, config.data
        encoder = f"{model.encoder} {data.image_size}px"
        renders = f"{RENDER_SIZE[preset]}px renders"
        cases = [
            LoopCase(preset, "fp32", "env"),
            LoopCase(preset, "bf16", "env"),
            LoopCase(preset, "bf16", f"learned {encoder}, {renders}", reward_model(preset)),
        ]
        if model.encoder == "resnet18":  # the reward's cost there; the small CNN's is small
            cases.append(
                LoopCase(
                    preset,
                    "bf16",
                    f"learned {encoder}, bf16 encoder",
                    reward_model(preset, bf16_encoder=True),
                )
            )
        for case in cases:
            rate = loop_rate(case, args.loop_seconds, args.threads)
            show("loop", (case.preset, case.precision, case.reward), rate, "env steps")


if __name__ == "__main__":
    main()
