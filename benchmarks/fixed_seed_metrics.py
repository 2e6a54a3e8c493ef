"""The metrics of a small pretraining and a small SAC run with fixed seeds, for checking
that a refactor changes no number: run it before and after on the same machine (float
results differ between CPUs, so compare within one) and compare the printed digests.

    python benchmarks/fixed_seed_metrics.py [--out DIR]

Prints one line per run: the sha256 of its metrics.jsonl without the timing fields,
then the last evaluation line. Takes about a minute on 2 cores.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
from pathlib import Path

import torch

from xirl_core.config import CollectConfig, PretrainConfig
from xirl_core.config.rl import RLConfig
from xirl_core.data import collect_dataset
from xirl_core.io import read_jsonl
from xirl_core.pretrain import pretrain
from xirl_core.reward import embed_goal
from xirl_core.rl import train_sac

TIMING = ("time", "wall", "_per_", "per_s", "/s", "data_share", "updates_per")


def metrics_digest(path: Path) -> tuple[str, dict]:
    """(sha256 of the records without timing fields, the last record with an eval)."""
    records = read_jsonl(path)
    kept = [{k: v for k, v in r.items() if not any(t in k for t in TIMING)} for r in records]
    text = json.dumps(kept, sort_keys=True)
    evals = [r for r in kept if any(k.startswith(("valid/", "eval/")) for k in r)]
    return hashlib.sha256(text.encode()).hexdigest()[:16], evals[-1] if evals else {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="folder for the runs")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="fixed-seed-"))
    torch.set_num_threads(1)
    data = out / "data"
    collect_dataset(
        CollectConfig(
            embodiments=["longstick", "gripper", "mediumstick"],
            num_demos=8,
            image_size=32,
            max_steps=200,
            out=data,
        )
    )
    config = PretrainConfig.model_validate(
        {
            "data": {"root": str(data), "holdout": "mediumstick", "image_size": 32},
            "model": {"width": 8, "embedding_dim": 8},
            "train": {"max_iters": 40, "eval_every": 20, "num_threads": 1, "device": "cpu"},
        }
    )
    run = pretrain(config, out / "pretrain")
    embed_goal(run)
    rl = RLConfig(
        embodiment="mediumstick",
        reward="learned",
        reward_run=str(run),
        steps=800,
        seed_steps=200,
        num_envs=4,
        eval_every=400,
        eval_episodes=2,
        device="cpu",
        torch_threads=1,
        sac={"hidden_sizes": [32, 32], "batch_size": 32},
    )
    rl_run = train_sac(rl, out / "rl")
    for name, folder in (("pretrain", run), ("train-rl", rl_run)):
        digest, last = metrics_digest(folder / "metrics.jsonl")
        print(f"{name}: metrics sha256 {digest}; last evaluation {json.dumps(last)}")


if __name__ == "__main__":
    main()
