"""Does the TCC reward teach a held-out body? SAC learning curves over seeds.

For one held-out embodiment: `xirl train-rl --preset cpu` with the TCC reward of the
encoder pretrained on the other three (``experiments/pretrain_quality.py`` writes it
to ``runs/quality/tcc-holdout-{emb}``), the sparse env reward, and the reward of the
untrained encoder of the same architecture, for several seeds (``--rewards`` also
offers ``tcc_env``, the TCC reward plus the sparse env reward, and ``tcc_same``, the
encoder trained on the embodiment itself). Every run is a
`xirl train-rl` process that resumes from its checkpoint, so the same command
continues after a crash or in a later session; ``--report`` draws the curves (mean and
standard deviation over seeds) and prints the table.

    python experiments/rl_cross_embodiment.py --embodiment mediumstick --steps 250000
    python experiments/rl_cross_embodiment.py --embodiment mediumstick --report
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from xirl_core.viz.learning_curves import curves_figure, seed_curve  # noqa: E402

XIRL = str(Path(sys.executable).with_name("xirl"))
# reward name -> (pretraining run under --pretrained, or None for the env reward; the
# weight of the sparse env reward added to the learned one)
REWARDS: dict[str, tuple[str | None, float]] = {
    "tcc": ("tcc-holdout-{emb}", 0.0),
    "env": (None, 0.0),
    "untrained": ("untrained-holdout-{emb}", 0.0),
    # the learned reward plus the sparse env reward
    "tcc_env": ("tcc-holdout-{emb}", 1.0),
    # the encoder trained on the embodiment itself (the paper's same-embodiment setting)
    "tcc_same": ("tcc-same-{emb}", 0.0),
}
DEFAULT_REWARDS = ("tcc", "env", "untrained")


def command(args: argparse.Namespace, reward: str, seed: int, out: Path) -> list[str]:
    if (out / "config.yaml").is_file():
        return [XIRL, "train-rl", "--resume", "--out", str(out), "--steps", str(args.steps)]
    base = [XIRL, "train-rl", "--embodiment", args.embodiment, "--preset", "cpu"]
    base += ["--seed", str(seed), "--steps", str(args.steps), "--out", str(out)]
    pretrained, env_weight = REWARDS[reward]
    if pretrained is None:
        return [*base, "--reward", "env"]
    run = args.pretrained / pretrained.format(emb=args.embodiment)
    weight = ["--env-reward-weight", str(env_weight)] if env_weight > 0 else []
    return [*base, "--reward", "tcc", "--pretrained", str(run), *weight]


def run_cell(args: argparse.Namespace, reward: str, seed: int) -> tuple[str, int, int]:
    out = args.out / f"{reward}-{args.embodiment}-s{seed}"
    log = args.out / "logs" / f"{reward}-{args.embodiment}-s{seed}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a", encoding="utf-8") as f:
        code = subprocess.call(command(args, reward, seed, out), stdout=f, stderr=f)
    return reward, seed, code


def records(run: Path) -> list[dict]:
    """The metrics records of a run folder (none if it has no metrics yet)."""
    path = run / "metrics.jsonl"
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a torn last line of a run still writing
    return out


def curves(root: Path, embodiment: str, reward: str) -> list[list[tuple[int, float]]]:
    """Per seed, (step, eval/success) of every evaluation so far."""
    out = []
    for run in sorted(root.glob(f"{reward}-{embodiment}-s*")):
        rows = [(r["step"], r["eval/success"]) for r in records(run) if "eval/success" in r]
        if rows:
            out.append(rows)
    return out


def per_seed_table(root: Path, embodiment: str, columns: int = 25) -> str:
    """Markdown: every run's eval success at evenly spaced steps, and its minutes."""
    runs = [
        (reward, run)
        for reward in REWARDS
        for run in sorted(root.glob(f"{reward}-{embodiment}-s*"))
        if any("eval/success" in r for r in records(run))
    ]
    if not runs:
        return ""
    last = max(r["step"] for _, run in runs for r in records(run) if "eval/success" in r)
    every = max(5000, -(-last // columns // 5000) * 5000)  # a multiple of the eval cadence
    lines = [
        f"| run | success every {every:,} steps | minutes |",
        "|---|---|---|",
    ]
    for _, run in runs:
        rows = records(run)
        success = {r["step"]: r["eval/success"] for r in rows if "eval/success" in r}
        shown = " ".join(f"{success[s]:.2f}" for s in sorted(success) if s % every == 0)
        wall = max((r["wall_time"] for r in rows if "wall_time" in r), default=0.0)
        lines.append(f"| {run.name} | {shown} | {wall / 60:.0f} |")
    return "\n".join(lines)


def report(args: argparse.Namespace) -> str:
    drawn = []
    lines = [
        f"held-out {args.embodiment}, `--preset cpu`; mean +- std over seeds at the steps every "
        "seed was evaluated at",
        "",
        "| reward | seeds | steps | final success | best mean success | first step mean >= 0.8 |",
        "|---|---|---|---|---|---|",
    ]
    for reward in REWARDS:
        per_seed = curves(args.out, args.embodiment, reward)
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
        {"": drawn}, f"held-out {args.embodiment}: SAC with each reward", panel_size=(6.4, 3.6)
    )
    figure = args.out / f"curves-{args.embodiment}.png"
    fig.savefig(figure, dpi=120)
    plt.close(fig)
    seeds = per_seed_table(args.out, args.embodiment)
    return "\n".join(lines) + f"\n\n(figure: {figure})" + (f"\n\n{seeds}" if seeds else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--embodiment", required=True)
    parser.add_argument(
        "--rewards", default=",".join(DEFAULT_REWARDS), help=f"of {', '.join(REWARDS)}"
    )
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--steps", type=int, default=250_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--pretrained", type=Path, default=Path("runs/quality"))
    parser.add_argument("--out", type=Path, default=Path("runs/rl-science"))
    parser.add_argument("--report", action="store_true")
    args = parser.parse_args()
    if not args.report:
        rewards = args.rewards.split(",")
        if unknown := [r for r in rewards if r not in REWARDS]:
            parser.error(f"unknown reward {unknown[0]!r}; known: {', '.join(REWARDS)}")
        cells = [(r, int(s)) for s in args.seeds.split(",") for r in rewards]
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            for reward, seed, code in pool.map(lambda c: run_cell(args, *c), cells):
                print(f"{reward} seed {seed}: exit {code}", flush=True)
    print(report(args))


if __name__ == "__main__":
    main()
