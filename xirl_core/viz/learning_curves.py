"""Learning curves of RL runs: ``eval/success`` against env steps, from metrics.jsonl.

Runs given together are grouped by name with the seed suffix (``-s0``, ``-s1``...)
removed, so the seeds of one setting become one line (their mean) with a band (their
standard deviation), as the paper plots its curves; a group's line has the evaluation
steps all of its seeds share, so it stops at the last one every seed has reached.
``plot_curve_panels`` draws curves grouped by the caller (``xirl report``: one panel
per embodiment, one line per algorithm). Both share ``curves_figure``'s look: one
legend below the panels, colour-blind-safe colours with a dash pattern each
(``xirl_core.viz.style``), "50k" step ticks.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.artist import Artist  # noqa: E402

from xirl_core.errors import RunError  # noqa: E402
from xirl_core.run_folder import METRICS_FILE, read_metrics  # noqa: E402
from xirl_core.viz.reward_plots import check_figure_path, save_figure, staged  # noqa: E402
from xirl_core.viz.style import (  # noqa: E402
    BAND_ALPHA,
    STEPS_FORMATTER,
    STEPS_LABEL,
    SUCCESS_LABEL,
    LineStyle,
    line_style,
)

SEED_SUFFIX = re.compile(r"-s\d+$")
# Characters of the figure title per inch of figure width at matplotlib's default size.
TITLE_CHARS_PER_INCH = 10.5


@dataclass(frozen=True)
class Curve:
    """One setting: evaluation steps, and success per seed (rows) at those steps."""

    label: str
    steps: np.ndarray  # (E,)
    success: np.ndarray  # (S, E)


def eval_points(run: Path, key: str = "eval/success") -> list[tuple[int, float]]:
    """(step, ``key``) of a run's evaluations so far; RunError if it has none."""
    if not (Path(run) / METRICS_FILE).is_file():
        raise RunError(f"not an RL run (no {METRICS_FILE}): {run}")
    points = [(int(r["step"]), float(r[key])) for r in read_metrics(run) if key in r]
    if not points:
        raise RunError(f"{run} has no evaluation yet (no {key} in its {METRICS_FILE})")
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


def draw_curves(ax: plt.Axes, curves: Sequence[Curve], styles: Mapping[str, LineStyle]) -> None:
    """Each curve's mean over seeds, with a light band of their standard deviation and
    a marker where it stops (the last step all its seeds reached); ``styles`` (label ->
    style) keeps a setting's look from panel to panel. Lines that coincide stay
    visible: each is drawn over the ones before it, thinner, with its own dashes and a
    smaller end marker, so the one below shows at its sides and through its gaps."""
    last = max(len(curves) - 1, 1)
    for order, curve in enumerate(curves):
        mean, std = curve.success.mean(axis=0), curve.success.std(axis=0)
        style = styles[curve.label]
        ax.plot(curve.steps, mean, color=style.colour, linestyle=style.dash,
                linewidth=2.2 - 0.8 * order / last, marker=style.marker,
                markevery=[len(mean) - 1], markersize=7.5 - 3.0 * order / last,
                zorder=3 + order, label=curve.label)  # fmt: skip
        if len(curve.success) > 1:
            ax.fill_between(curve.steps, mean - std, mean + std, color=style.colour,
                            alpha=BAND_ALPHA, linewidth=0, zorder=1)  # fmt: skip
    ax.set_xlabel(STEPS_LABEL)
    ax.xaxis.set_major_formatter(STEPS_FORMATTER)
    ax.set_xlim(left=0)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)


def curves_figure(
    panels: Mapping[str, Sequence[Curve]],
    title: str | None = None,
    panel_size: tuple[float, float] = (4.0, 3.2),
) -> plt.Figure:
    """One panel per entry of ``panels`` (title -> its curves), side by side on one
    success axis, with one legend for all of them below the panels: repeated in every
    panel it would hide the curves. The caller closes the figure."""
    labels = list(dict.fromkeys(c.label for curves in panels.values() for c in curves))
    styles = {label: line_style(i) for i, label in enumerate(labels)}
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(panel_size[0] * n, panel_size[1] + 0.9),
                             sharey=True, squeeze=False, layout="constrained")  # fmt: skip
    fig.get_layout_engine().set(wspace=0.06)  # room between one panel's last tick and the next's 0
    for ax, (name, curves) in zip(axes[0], panels.items(), strict=True):
        draw_curves(ax, curves, styles)
        if name:
            ax.set_title(name)
    axes[0][0].set_ylabel(SUCCESS_LABEL)
    handles = {h.get_label(): h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]}
    note, names = _seed_note(panels, labels)
    _shared_legend(fig, [handles[label] for label in labels], names, note)
    if title:  # wrapped to the figure's width: one panel is narrower than a title line
        fig.suptitle(
            textwrap.fill(title, width=max(30, round(TITLE_CHARS_PER_INCH * n * panel_size[0])))
        )
    return fig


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
    fig = curves_figure({"": curves}, title or "learning curves", panel_size=(6.4, 3.6))
    with staged(out) as (tmp,):
        save_figure(fig, tmp, out)
    plt.close(fig)
    return out


def plot_curve_panels(
    panels: Mapping[str, Sequence[Curve]], outs: Sequence[Path], title: str | None = None
) -> list[Path]:
    """``curves_figure`` written to every file of ``outs`` (e.g. .png and .pdf), all
    renamed into place together."""
    outs = [Path(o) for o in outs]
    if not panels:
        raise RunError("no learning curve to draw")
    for out in outs:
        check_figure_path(out)
    fig = curves_figure(panels, title)
    with staged(*outs) as temps:
        for tmp, out in zip(temps, outs, strict=True):
            save_figure(fig, tmp, out)
    plt.close(fig)
    return outs


def _shared_legend(fig: plt.Figure, handles: list[Artist], names: list[str], title: str) -> None:
    """One legend below the panels, in as many columns (at most 6) as fit the figure's
    width: a wider legend would be cut off at the figure's edges."""
    renderer = fig.canvas.get_renderer()
    for ncols in range(min(len(names), 6), 0, -1):
        legend = fig.legend(handles, names, loc="outside lower center", ncols=ncols,
                            title=title, frameon=False)  # fmt: skip
        if ncols == 1 or legend.get_window_extent(renderer).width <= 0.98 * fig.bbox.width:
            return
        legend.remove()


def _seed_note(
    panels: Mapping[str, Sequence[Curve]], labels: Sequence[str]
) -> tuple[str, list[str]]:
    """The legend's title and its entries' names: the seed count once in the title when
    every curve has the same, else beside each name (as a range across panels)."""
    seeds: dict[str, set[int]] = {label: set() for label in labels}
    for curves in panels.values():
        for curve in curves:
            seeds[curve.label].add(len(curve.success))
    counts = set().union(*seeds.values())
    if len(counts) == 1:
        (count,) = counts
        note = "one seed" if count == 1 else f"mean ± std over {count} seeds"
        return note, list(labels)
    names = []
    for label in labels:
        low, high = min(seeds[label]), max(seeds[label])
        span = f"{low}" if low == high else f"{low}-{high}"
        names.append(f"{label} ({span} seed{'' if span == '1' else 's'})")
    return "mean ± std over seeds", names
