"""Learning curves of RL runs: ``eval/success`` against env steps, from metrics.jsonl.

Runs given together are grouped by name with the seed suffix (``-s0``, ``-s1``...)
removed, so the seeds of one setting become one line (their mean) with a band (their
standard deviation), as the paper plots its curves; a group's line stops at the last
evaluation every one of its seeds has reached.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from xirl_core.errors import RunError  # noqa: E402
from xirl_core.io import read_jsonl  # noqa: E402
from xirl_core.viz.reward_plots import check_figure_path, save_figure, staged  # noqa: E402

SEED_SUFFIX = re.compile(r"-s\d+$")


@dataclass(frozen=True)
class Curve:
    """One setting: evaluation steps, and success per seed (rows) at those steps."""

    label: str
    steps: np.ndarray  # (E,)
    success: np.ndarray  # (S, E)


def eval_points(run: Path) -> list[tuple[int, float]]:
    """(step, eval/success) of a run's evaluations so far; RunError if it has none."""
    path = Path(run) / "metrics.jsonl"
    if not path.is_file():
        raise RunError(f"not an RL run (no metrics.jsonl): {run}")
    points = [(int(r["step"]), float(r["eval/success"])) for r in read_jsonl(path)
              if "eval/success" in r]  # fmt: skip
    if not points:
        raise RunError(f"{run} has no evaluation yet (no eval/success in its metrics.jsonl)")
    return points


def group_curves(runs: Sequence[Path]) -> list[Curve]:
    groups: dict[str, list[list[tuple[int, float]]]] = {}
    for run in runs:
        groups.setdefault(SEED_SUFFIX.sub("", Path(run).name), []).append(eval_points(run))
    curves = []
    for label, seeds in groups.items():
        n = min(len(points) for points in seeds)
        steps = np.array([s for s, _ in seeds[0][:n]])
        success = np.array([[v for _, v in points[:n]] for points in seeds])
        curves.append(Curve(label, steps, success))
    return curves


def plot_learning_curves(runs: Sequence[Path], out: Path, title: str | None = None) -> Path:
    """Draw the runs' curves into ``out`` (any matplotlib format); returns ``out``."""
    out = Path(out)
    if not runs:
        raise RunError("no run given: name at least one RL run folder")
    check_figure_path(out)
    curves = group_curves(runs)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for curve in curves:
        mean, std = curve.success.mean(axis=0), curve.success.std(axis=0)
        seeds = len(curve.success)
        ax.plot(
            curve.steps,
            mean,
            marker="o",
            ms=3,
            label=f"{curve.label} ({seeds} seed{'s' if seeds > 1 else ''})",
        )
        if seeds > 1:
            ax.fill_between(curve.steps, mean - std, mean + std, alpha=0.2)
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval success (fraction of debris in the goal)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title or "learning curves")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with staged(out) as (tmp,):
        save_figure(fig, tmp, out)
    plt.close(fig)
    return out
