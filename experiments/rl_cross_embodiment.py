"""The per-seed tables and curves of docs/results.md's "Earlier physics" runs made before
sweeps, from records/rl-science.

The runs were made before ``xirl sweep`` (``experiments/grids/rl-science*.yaml`` run
them now; ``xirl report`` reads those): plain `xirl train-rl` run folders named
``{reward}-{embodiment}-s{seed}``, rewarded by the TCC encoder trained on the other
bodies (``tcc``), the sparse env reward (``env``), the untrained encoder
(``untrained``), TCC plus the env reward (``tcc_env``) or the encoder trained on the
body itself (``tcc_same``). For one held-out embodiment this prints the mean +- std
over seeds (at the steps every seed was evaluated at) and every run's success at
evenly spaced steps, and draws the curves into ROOT/curves-{embodiment}.png:

    python experiments/rl_cross_embodiment.py records/rl-science --embodiment mediumstick
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from xirl_core.io import read_jsonl
from xirl_core.run_folder import METRICS_FILE
from xirl_core.viz.learning_curves import curves_figure, seed_curve

# in the tables' order; the first three are listed even when they have no run
REWARDS = ("tcc", "env", "untrained", "tcc_env", "tcc_same")
DEFAULT_REWARDS = ("tcc", "env", "untrained")


def runs_of(root: Path, embodiment: str, reward: str) -> list[Path]:
    return sorted(root.glob(f"{reward}-{embodiment}-s*"))


def evaluations(run: Path) -> list[tuple[int, float]]:
    """(step, eval/success) of every evaluation of a run so far."""
    return [(r["step"], r["eval/success"]) for r in read_jsonl(run / METRICS_FILE)
            if "eval/success" in r]  # fmt: skip


def per_seed_table(root: Path, embodiment: str, columns: int = 25) -> str:
    """Markdown: every run's eval success at evenly spaced steps, and its minutes."""
    runs = [run for reward in REWARDS for run in runs_of(root, embodiment, reward)
            if evaluations(run)]  # fmt: skip
    if not runs:
        return ""
    last = max(step for run in runs for step, _ in evaluations(run))
    every = max(5000, -(-last // columns // 5000) * 5000)  # a multiple of the eval cadence
    lines = [
        f"| run | success every {every:,} steps | minutes |",
        "|---|---|---|",
    ]
    for run in runs:
        success = dict(evaluations(run))
        shown = " ".join(f"{success[s]:.2f}" for s in sorted(success) if s % every == 0)
        rows = read_jsonl(run / METRICS_FILE)
        wall = max((r["wall_time"] for r in rows if "wall_time" in r), default=0.0)
        lines.append(f"| {run.name} | {shown} | {wall / 60:.0f} |")
    return "\n".join(lines)


def report(root: Path, embodiment: str) -> str:
    drawn = []
    lines = [
        f"held-out {embodiment}, `--preset cpu`; mean +- std over seeds at the steps every "
        "seed was evaluated at",
        "",
        "| reward | seeds | steps | final success | best mean success | first step mean >= 0.8 |",
        "|---|---|---|---|---|---|",
    ]
    for reward in REWARDS:
        per_seed = [p for p in map(evaluations, runs_of(root, embodiment, reward)) if p]
        if not per_seed and reward not in DEFAULT_REWARDS:
            continue
        if not per_seed:
            lines.append(f"| {reward} | 0 | | not run | | |")
            continue
        curve = seed_curve(reward, per_seed)  # the steps every seed was evaluated at
        steps, values = curve.steps, curve.success
        if not len(steps):
            lines.append(f"| {reward} | {len(per_seed)} | | no step common to all seeds | | |")
            continue
        mean, std = values.mean(axis=0), values.std(axis=0)
        drawn.append(curve)
        reached = steps[np.flatnonzero(mean >= 0.8)]
        first = f"{reached[0]:,}" if len(reached) else "not reached"
        lines.append(
            f"| {reward} | {len(per_seed)} | {steps[-1]:,} | {mean[-1]:.2f} +- {std[-1]:.2f} | "
            f"{mean.max():.2f} | {first} |"
        )
    # xirl visualize curves' and xirl report's look: one legend below, 50k ticks
    fig = curves_figure(
        {"": drawn}, f"held-out {embodiment}: SAC with each reward", panel_size=(6.4, 3.6)
    )
    figure = root / f"curves-{embodiment}.png"
    fig.savefig(figure, dpi=120)
    plt.close(fig)
    seeds = per_seed_table(root, embodiment)
    return "\n".join(lines) + f"\n\n(figure: {figure})" + (f"\n\n{seeds}" if seeds else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path, help="The run folders (records/rl-science).")
    parser.add_argument("--embodiment", required=True, help="The held-out body.")
    args = parser.parse_args()
    if not args.root.is_dir():
        parser.error(f"{args.root} is not a folder")
    print(report(args.root, args.embodiment))


if __name__ == "__main__":
    main()
