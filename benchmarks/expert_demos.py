"""The scripted experts' success, demo length and strategy figures (docs/experts.md).

Usage: python benchmarks/expert_demos.py [--seeds 200] [--noise 0.1]
TestLayout with the horizon lifted to 300; an episode ends when solved.
"""

from __future__ import annotations

import argparse

import numpy as np

from xmagical.experts.rollouts import rollout


def strategy_figure(embodiment: str, runs) -> str:
    solved = [r for r in runs if r.length is not None]
    if embodiment == "longstick":
        share = np.mean([r.together() >= 2 for r in solved])
        return f"{share:.0%} of demos: two blocks enter within 3 steps of each other"
    if embodiment == "mediumstick":
        return f"{np.mean([r.together() == 2 for r in solved]):.0%} of demos push a pair together"
    if embodiment == "shortstick":
        return f"{np.mean([r.together() == 1 for r in solved]):.0%} of demos: one block at a time"
    moving = sum(r.moving for r in runs)
    closed = sum(r.moving_closed for r in runs) / max(moving, 1)
    return f"{closed:.0%} of the steps where a block moves fast, the fingers are closed on it"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--noise", type=float, default=0.1)
    args = parser.parse_args()
    print("| embodiment | success | length (steps) mean +- std | strategy figure |")
    print("|---|---|---|---|")
    for emb in ("longstick", "mediumstick", "shortstick", "gripper"):
        runs = [rollout(emb, seed, args.noise) for seed in range(args.seeds)]
        lengths = np.array([r.length for r in runs if r.length is not None])
        success = len(lengths) / len(runs)
        figure = strategy_figure(emb, runs)
        print(f"| {emb} | {success:.3f} | {lengths.mean():.1f} +- {lengths.std():.1f} | {figure} |")


if __name__ == "__main__":
    main()
