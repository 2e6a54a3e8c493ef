"""First light: does a CPU-trained TCC reward teach an unseen body? (held-out mediumstick)

Runs the whole experiment of docs/first-light.md, stage by stage; every stage resumes
(finished work is skipped, interrupted training continues from its checkpoint), so the
same command can be run again after a crash or across sessions:

    python experiments/first_light.py                  # every stage
    python experiments/first_light.py --stage check    # one stage (and what it needs)

Stages: collect (150 demos per body at 64 px) -> pretrain (TCC on gripper, shortstick,
longstick; and the untrained control) -> goal (goal embedding, distance scale) ->
check (Spearman of each reward vs progress and debris height) -> rl (SAC on
mediumstick: tcc, env, debris_height, untrained rewards x seeds) -> report (curves).
Wall-clock per stage goes to ROOT/timings.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from xirl_core.config import CollectConfig, PretrainConfig
from xirl_core.data import collect_dataset
from xirl_core.data.dataset import list_videos
from xirl_core.evaluation.reward_check import correlations, demo_frames, noisy_rollouts
from xirl_core.io import atomic_write_bytes
from xirl_core.reward import embed_goal, load_reward
from xirl_core.train.pretrain import pretrain, write_untrained_run

HOLDOUT = "mediumstick"
IMAGE_SIZE = 64
ENCODERS = ("tcc", "untrained")


def write_json(path: Path, data: dict) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=2) + "\n").encode())


class Experiment:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.root = Path(args.root)
        self.data = Path(args.data)
        self.root.mkdir(parents=True, exist_ok=True)
        self.timings_path = self.root / "timings.json"
        self.timings = (
            json.loads(self.timings_path.read_text()) if self.timings_path.exists() else {}
        )

    def timed(self, name: str, fn: Callable[[], None]) -> None:
        start = time.time()
        print(f"[first-light] stage {name} ...", flush=True)
        fn()
        elapsed = time.time() - start
        # A stage that found its work done takes no time: keep the first real timing.
        if elapsed > 5 or name not in self.timings:
            self.timings[name] = round(elapsed, 1)
        write_json(self.timings_path, self.timings)
        print(f"[first-light] stage {name} done in {elapsed:.0f} s", flush=True)

    # -- stages ----------------------------------------------------------------------
    def collect(self) -> None:
        config = CollectConfig(
            out=self.data, num_demos=self.args.demos, image_size=IMAGE_SIZE, workers=2
        )
        collect_dataset(config)

    def pretrain_config(self) -> PretrainConfig:
        return PretrainConfig.model_validate(
            {
                "data": {"root": str(self.data), "holdout": HOLDOUT, "image_size": IMAGE_SIZE},
                "train": {"max_iters": self.args.iters, "num_threads": self.args.threads},
            }
        )

    def pretrain(self) -> None:
        config = self.pretrain_config()
        pretrain(config, self.root / "tcc", on_log=self._print_log)
        write_untrained_run(config, self.root / "untrained")

    @staticmethod
    def _print_log(record: dict) -> None:
        if "valid/loss" in record:
            print(f"  iter {record.get('iter')}: valid/loss {record['valid/loss']:.4f}", flush=True)

    def goal(self) -> None:
        for name in ENCODERS:
            info = embed_goal(self.root / name, self.data)
            print(f"  {name}: distance_scale {info['distance_scale']:.3f}")

    def check(self) -> None:
        demos = list_videos(self.data, embodiments=[HOLDOUT])[: self.args.check_demos]
        demo_items = [demo_frames(r) for r in demos]
        rollouts = noisy_rollouts(HOLDOUT, self.args.check_rollouts, IMAGE_SIZE, seed=0)
        results: dict[str, dict] = {}
        for name in ENCODERS:
            reward = load_reward(self.root / name)
            results[name] = {
                "demos": correlations(reward, demo_items),
                "rollouts": correlations(reward, rollouts),
            }
        write_json(self.root / "reward_check.json", results)
        print(json.dumps(results, indent=2))

    def run_all(self, stages: list[str]) -> None:
        for name in stages:
            self.timed(name, getattr(self, name))


STAGES = ["collect", "pretrain", "goal", "check"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default="runs/first_light", help="Where runs and results go.")
    parser.add_argument("--data", default="data/first_light", help="The dataset folder.")
    parser.add_argument("--stage", choices=[*STAGES, "all"], default="all")
    parser.add_argument("--demos", type=int, default=150, help="Demos per embodiment.")
    parser.add_argument("--iters", type=int, default=6000, help="TCC iterations.")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (pretrain).")
    parser.add_argument("--check-demos", type=int, default=60)
    parser.add_argument("--check-rollouts", type=int, default=60)
    args = parser.parse_args(argv)
    stages = STAGES if args.stage == "all" else STAGES[: STAGES.index(args.stage) + 1]
    Experiment(args).run_all(stages)


if __name__ == "__main__":
    main()
