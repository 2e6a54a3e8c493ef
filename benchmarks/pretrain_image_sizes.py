"""Does the small-CNN recipe (cpu-small) train at every image size? TCC at each, scored.

Usage: python benchmarks/pretrain_image_sizes.py --data data/xm96 [--holdout longstick]
       [--sizes 48,64,96,112,128] [--max-iters 1000] [--threads 1]
       [--out runs/bench/image-sizes] [--set key=value ...] [--report]

For each size: ``xirl pretrain --preset cpu-small --holdout H --set data.image_size=S`` (plus
the ``--set`` given, e.g. ``--set optim.weight_decay=1e-4 --set model.depth=4`` for the
recipe before the small CNN's depth followed the image size), then one row: the depth
it was built with, seconds per iteration (the trainer's mean ``train/s_per_iter``),
the last ``valid/loss`` against the trivial loss (uniform matching: a run at it
learned nothing), the held-out body's cross-body Kendall's tau, the mean of every
body's, and the run's learning verdict. Runs resume, so the same command continues
after a crash; ``--report`` prints the table of what has finished. Pretraining takes
every core by default: on a shared machine keep ``--threads 1``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from xirl_core import run_folder as rf
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.errors import RunError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.pretrain import pretrain


def run_config(args: argparse.Namespace, size: int) -> PretrainConfig:
    layer = {
        "data": {"root": str(args.data), "holdout": args.holdout, "image_size": size},
        "train": {"max_iters": args.max_iters, "num_threads": args.threads},
    }
    return resolve_layers(PretrainConfig, pretrain_preset("cpu-small"), layer, sets=args.set)


def row(run: Path, holdout: str) -> dict[str, Any] | None:
    """The figures of a finished run (None while it is not)."""
    try:
        meta = rf.read_metadata(run, PRETRAINING_RUN)
    except RunError:  # not started
        return None
    if meta.get("status") != "finished":
        return None
    records = rf.read_metrics(run)
    last = [r for r in records if "valid/loss" in r][-1]
    speeds = [r["train/s_per_iter"] for r in records if "train/s_per_iter" in r]
    crosses = [v for k, v in last.items() if k.startswith("valid/tau_cross/")]
    verdict = meta.get("learning_check") or {}
    return {
        "size": meta["image_size"],
        "depth": rf.read_config(run, PRETRAINING_RUN).model.depth,
        "iters": meta["iterations"],
        "s_per_iter": float(np.median(speeds)),
        "loss": last["valid/loss"],
        "trivial": last.get("valid/trivial_loss"),
        "tau_held_out": last[f"valid/tau_cross/{holdout}"],
        "tau_mean": float(np.mean(crosses)),
        "learning": verdict.get("learning"),
    }


def report(out: Path, holdout: str, sizes: list[int]) -> None:
    print(
        "| px | depth | iterations | s/iter | valid/loss (trivial) | tau cross "
        f"{holdout} | tau cross, mean of bodies | learning |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for size in sizes:
        r = row(out / f"{size}px", holdout)
        if r is None:
            continue
        trivial = "-" if r["trivial"] is None else f"{r['trivial']:.4f}"
        print(
            f"| {r['size']} | {r['depth']} | {r['iters']} | {r['s_per_iter']:.3f} | "
            f"{r['loss']:.4f} ({trivial}) | {r['tau_held_out']:.3f} | {r['tau_mean']:.3f} | "
            f"{'yes' if r['learning'] else 'no' if r['learning'] is False else '-'} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("data/xm96"))
    parser.add_argument("--holdout", default="longstick")
    parser.add_argument("--sizes", default="48,64,96,112,128")
    parser.add_argument("--max-iters", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("runs/bench/image-sizes"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--report", action="store_true", help="Only print the table.")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    if not args.report:
        for size in sizes:
            print(f"{size} px: {args.out / f'{size}px'}", flush=True)
            pretrain(run_config(args, size), args.out / f"{size}px", on_note=print)
    report(args.out, args.holdout, sizes)


if __name__ == "__main__":
    main()
