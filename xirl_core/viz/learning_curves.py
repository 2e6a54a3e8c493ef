"""Learning curves of RL runs: ``eval/success`` against env steps, from metrics.jsonl.

Runs given together are grouped by name with the seed suffix (``-s0``, ``-s1``...)
removed, so the seeds of one setting become one line (their mean) with a band (their
standard deviation), as the paper plots its curves; a group's line has the evaluation
steps all of its seeds share, so it stops at the last one every seed has reached.
``plot_curve_panels`` draws curves grouped by the caller (``xirl report``: one panel
per embodiment, one line per algorithm).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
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


def seed_curve(label: str, seeds: Sequence[Sequence[tuple[int, float]]]) -> Curve:
    """One setting's curve at the steps every seed was evaluated at: seeds may differ
    in cadence (``eval_every``) or in how far they have got, and pairing them by
    position would put one seed's 50k beside another's 100k. Empty when they share no
    step."""
    by_step = [dict(points) for points in seeds]
    common = set.intersection(*(set(d) for d in by_step)) if by_step else set()
    steps = np.array(sorted(common), dtype=np.int64)
    success = np.array([[d[s] for s in steps] for d in by_step], dtype=np.float64)
    return Curve(label, steps, success.reshape(len(by_step), len(steps)))


def group_curves(runs: Sequence[Path]) -> list[Curve]:
    groups: dict[str, list[list[tuple[int, float]]]] = {}
    for run in runs:
        groups.setdefault(SEED_SUFFIX.sub("", Path(run).name), []).append(eval_points(run))
    return [seed_curve(label, seeds) for label, seeds in groups.items()]


def first_step_reaching(curve: Curve, threshold: float) -> int | None:
    """The first evaluation step where the mean over seeds is at least ``threshold``."""
    reached = np.flatnonzero(curve.success.mean(axis=0) >= threshold)
    return int(curve.steps[reached[0]]) if len(reached) else None


def draw_curves(
    ax: plt.Axes, curves: Sequence[Curve], title: str, colours: Mapping[str, str] | None = None
) -> None:
    """Each curve's mean over seeds, with a band of their standard deviation;
    ``colours`` (label -> colour) keeps a setting's colour from panel to panel."""
    for curve in curves:
        mean, std = curve.success.mean(axis=0), curve.success.std(axis=0)
        seeds = len(curve.success)
        colour = (colours or {}).get(curve.label)
        (line,) = ax.plot(
            curve.steps,
            mean,
            marker="o",
            ms=3,
            color=colour,
            label=f"{curve.label} ({seeds} seed{'s' if seeds > 1 else ''})",
        )
        if seeds > 1:
            ax.fill_between(curve.steps, mean - std, mean + std, alpha=0.2, color=line.get_color())
    ax.set_xlabel("env steps")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def plot_learning_curves(runs: Sequence[Path], out: Path, title: str | None = None) -> Path:
    """Draw the runs' curves into ``out`` (any matplotlib format); returns ``out``."""
    out = Path(out)
    if not runs:
        raise RunError("no run given: name at least one RL run folder")
    check_figure_path(out)
    curves = group_curves(runs)
    for curve in curves:
        if not len(curve.steps):
            raise RunError(f"the seeds of {curve.label} share no evaluation step")
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    draw_curves(ax, curves, title or "learning curves")
    ax.set_ylabel("eval success (fraction of debris in the goal)")
    fig.tight_layout()
    with staged(out) as (tmp,):
        save_figure(fig, tmp, out)
    plt.close(fig)
    return out


def plot_curve_panels(
    panels: Mapping[str, Sequence[Curve]], outs: Sequence[Path], title: str | None = None
) -> list[Path]:
    """One panel per entry of ``panels`` (title -> its curves), side by side, as the
    paper draws one per embodiment; written to every file of ``outs`` (e.g. .png and
    .pdf), all renamed into place together."""
    outs = [Path(o) for o in outs]
    if not panels:
        raise RunError("no learning curve to draw")
    for out in outs:
        check_figure_path(out)
    labels = list(dict.fromkeys(c.label for curves in panels.values() for c in curves))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colours = {label: cycle[i % len(cycle)] for i, label in enumerate(labels)}
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(4.4 * n, 3.8), squeeze=False)
    for ax, (name, curves) in zip(axes[0], panels.items(), strict=True):
        draw_curves(ax, curves, name, colours)
    axes[0][0].set_ylabel("eval success")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with staged(*outs) as temps:
        for tmp, out in zip(temps, outs, strict=True):
            save_figure(fig, tmp, out)
    plt.close(fig)
    return outs
