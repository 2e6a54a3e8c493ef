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
import contextlib
import fcntl
import json
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from xirl_core.config import CollectConfig, PretrainConfig  # noqa: E402
from xirl_core.data import collect_dataset  # noqa: E402
from xirl_core.data.dataset import list_videos  # noqa: E402
from xirl_core.evaluation.reward_check import correlations, demo_frames, noisy_rollouts  # noqa: E402
from xirl_core.io import atomic_write_bytes  # noqa: E402
from xirl_core.pretrain import pretrain, write_untrained_run  # noqa: E402
from xirl_core.reward import embed_goal, load_reward  # noqa: E402

HOLDOUT = "mediumstick"
IMAGE_SIZE = 64
ENCODERS = ("tcc", "untrained")
# RL reward -> (RLConfig reward kind, pretraining run it needs or None).
RL_REWARDS = {
    "tcc": ("learned", "tcc"),
    "env": ("env", None),
    "debris_height": ("debris_height", None),
    "untrained": ("learned", "untrained"),
}
# SAC for a 2-core CPU (first light): the cpu preset's 2 x 256 networks, half an update
# per transition (updates are the bottleneck at ~100/s), 2000 random steps first.
RL_OVERRIDES = {
    "updates_per_step": 0.5,
    "seed_steps": 2000,
    "eval_every": 5000,
    "eval_episodes": 20,
    "num_envs": 8,
    "torch_threads": 1,
}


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

    # -- RL ----------------------------------------------------------------------------
    def rl_dir(self, reward: str, seed: int) -> Path:
        return self.root / "rl" / f"{reward}-s{seed}"

    def rl_queue(self) -> list[tuple[str, int]]:
        """Seed by seed, so that an interrupted grid has whole seeds of every reward."""
        rewards = self.args.rewards.split(",")
        return [(r, s) for s in range(self.args.seeds) for r in rewards]

    def rl(self) -> None:
        todo = [(r, s) for r, s in self.rl_queue() if not self._side(r, s, "done.json").exists()]
        print(f"  {len(todo)} RL runs to do, {self.args.jobs} at a time", flush=True)

        def run_one(item: tuple[str, int]) -> int:
            reward, seed = item
            self.rl_dir(reward, seed).parent.mkdir(parents=True, exist_ok=True)
            cmd = [
                sys.executable,
                __file__,
                "--root",
                str(self.root),
                "--data",
                str(self.data),
                "--rl-one",
                reward,
                "--seed",
                str(seed),
                "--rl-steps",
                str(self.args.rl_steps),
            ]
            with open(self._side(reward, seed, "log"), "a") as log:
                code = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT)
            print(f"  rl {reward} seed {seed}: exit {code}", flush=True)
            return code

        with ThreadPoolExecutor(self.args.jobs) as pool:
            codes = list(pool.map(run_one, todo))
        if any(codes):
            raise SystemExit(f"{sum(c != 0 for c in codes)} RL runs failed; see rl/*.log")

    def rl_one(self, reward: str, seed: int) -> None:
        from xirl_core.config.rl import rl_preset
        from xirl_core.rl import train_sac

        kind, run = RL_REWARDS[reward]
        out = self.rl_dir(reward, seed)
        with _locked(self._side(reward, seed, "lock")):
            config = rl_preset(
                "cpu",
                HOLDOUT,
                reward=kind,
                seed=seed,
                steps=self.args.rl_steps,
                reward_run=str(self.root / run) if run else None,
                **RL_OVERRIDES,
            )
            start = time.time()
            train_sac(config, out, on_log=_print_eval)
            write_json(
                self._side(reward, seed, "done.json"), {"wall_s": round(time.time() - start, 1)}
            )

    def _side(self, reward: str, seed: int, suffix: str) -> Path:
        """Files of ours beside an RL run folder (its log, lock, done marker)."""
        folder = self.rl_dir(reward, seed)
        return folder.with_name(f"{folder.name}.{suffix}")

    # -- report --------------------------------------------------------------------------
    def report(self) -> None:
        curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for reward, seed in self.rl_queue():
            path = self.rl_dir(reward, seed) / "metrics.jsonl"
            if not self._side(reward, seed, "done.json").exists():
                continue  # unfinished runs would cut every seed's curve short
            rows = [json.loads(line) for line in path.read_text().splitlines() if line]
            evals = [(r["step"], r["eval/success"]) for r in rows if "eval/success" in r]
            if evals:
                steps, scores = map(np.asarray, zip(*evals, strict=True))
                curves.setdefault(reward, []).append((steps, scores))
        table = {}
        fig, ax = plt.subplots(figsize=(6, 4))
        for reward, runs in curves.items():
            n = min(len(s) for s, _ in runs)
            steps = runs[0][0][:n]
            scores = np.stack([sc[:n] for _, sc in runs])
            mean, std = scores.mean(0), scores.std(0)
            ax.plot(steps, mean, label=f"{reward} ({len(runs)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
            table[reward] = {
                "seeds": len(runs),
                "steps": int(steps[-1]),
                "final_mean": float(mean[-1]),
                "final_std": float(std[-1]),
                "final_per_seed": [float(x) for x in scores[:, -1]],
            }
        ax.set_xlabel("env steps")
        ax.set_ylabel("eval score (fraction of debris in goal)")
        ax.set_title(f"SAC on held-out {HOLDOUT}")
        ax.set_ylim(-0.02, 1.02)
        ax.legend()
        fig.tight_layout()
        for ext in ("png", "pdf"):
            fig.savefig(self.root / f"curves.{ext}")
        write_json(self.root / "rl_summary.json", table)
        print(json.dumps(table, indent=2))

    def run_all(self, stages: list[str]) -> None:
        for name in stages:
            self.timed(name, getattr(self, name))


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """One process per RL run folder: a second one fails at once instead of interleaving."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        yield


def _print_eval(record: dict) -> None:
    if "eval/success" in record:
        print(f"step {record['step']}: eval/success {record['eval/success']:.3f}", flush=True)


STAGES = ["collect", "pretrain", "goal", "check", "rl", "report"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default="runs/first_light", help="Where runs and results go.")
    parser.add_argument("--data", default="data/first_light", help="The dataset folder.")
    parser.add_argument("--stage", choices=[*STAGES, "all"], default="all")
    parser.add_argument("--demos", type=int, default=150, help="Demos per embodiment.")
    parser.add_argument("--iters", type=int, default=4000, help="TCC iterations.")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (pretrain).")
    parser.add_argument("--check-demos", type=int, default=60)
    parser.add_argument("--check-rollouts", type=int, default=60)
    parser.add_argument("--rewards", default=",".join(RL_REWARDS), help="RL rewards to run.")
    parser.add_argument("--seeds", type=int, default=3, help="RL seeds per reward.")
    parser.add_argument("--rl-steps", type=int, default=100_000, help="Env steps per RL run.")
    parser.add_argument("--jobs", type=int, default=2, help="RL runs at once.")
    parser.add_argument(
        "--only", action="store_true", help="Run --stage alone, not its prerequisites."
    )
    parser.add_argument("--rl-one", choices=list(RL_REWARDS), help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    experiment = Experiment(args)
    if args.rl_one:
        experiment.rl_one(args.rl_one, args.seed)
        return
    if args.stage == "all":
        stages = STAGES
    elif args.only:
        stages = [args.stage]
    else:
        stages = STAGES[: STAGES.index(args.stage) + 1]
    experiment.run_all(stages)


if __name__ == "__main__":
    main()
