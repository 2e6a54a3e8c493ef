"""Demos per minute that ``collect`` writes, per embodiment, with 1 and 2 workers.

Usage: python benchmarks/collect_throughput.py [--demos 20] [--image-size 384]
       [--policy scripted] [--format png]

Each (embodiment, workers) setting collects ``--demos`` demos into a fresh temporary
folder; the time includes starting the worker processes, as a real run's does. The
last line projects the time of the default dataset (4 embodiments x 1000 demos) with
2 workers from the 2-worker rates.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from xirl_core.config import CollectConfig
from xirl_core.config.fields import EMBODIMENTS
from xirl_core.data import collect_dataset

FULL_DATASET_DEMOS = 1000  # per embodiment: CollectConfig's default num_demos


def measure(
    embodiment: str, workers: int, args: argparse.Namespace, root: Path
) -> tuple[float, dict]:
    config = CollectConfig(
        embodiments=[embodiment],
        num_demos=args.demos,
        out=root / f"{embodiment}-{workers}",
        image_size=args.image_size,
        policy=args.policy,
        format=args.format,
        workers=workers,
    )
    start = time.perf_counter()
    summary = collect_dataset(config)
    return time.perf_counter() - start, summary.stats(embodiment)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--image-size", type=int, default=384)
    parser.add_argument("--policy", default="scripted")
    parser.add_argument("--format", default="png")
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(
        f"{args.demos} demos per setting, {args.image_size} px, policy {args.policy}, "
        f"{args.format}, {cores} cores"
    )
    print(
        f"{'embodiment':<12} {'workers':>7} {'seconds':>8} {'demos/min':>10} "
        f"{'kept/attempts':>14} {'steps mean':>10}"
    )
    rate2: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="xirl-bench-") as tmp:
        for emb in EMBODIMENTS:
            for workers in (1, 2):
                seconds, stats = measure(emb, workers, args, Path(tmp))
                per_min = stats["demos"] / seconds * 60.0
                if workers == 2:
                    rate2[emb] = per_min
                mean = "-" if stats["steps_mean"] is None else f"{stats['steps_mean']:.1f}"
                print(
                    f"{emb:<12} {workers:>7} {seconds:>8.1f} {per_min:>10.0f} "
                    f"{stats['demos']:>6}/{stats['attempts']:<7} {mean:>10}"
                )
    if all(rate > 0 for rate in rate2.values()):
        minutes = sum(FULL_DATASET_DEMOS / rate for rate in rate2.values())
        print(
            f"projected: {len(EMBODIMENTS)} x {FULL_DATASET_DEMOS} demos with 2 workers "
            f"~ {minutes:.1f} min"
        )
    else:
        print("projected: n/a (an embodiment kept no demo)")


if __name__ == "__main__":
    main()
