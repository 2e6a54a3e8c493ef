"""The XIRL paper's Fig. 2 for a dataset: where each embodiment's agent and debris went.

One row per embodiment, three panels: a heat map of the agent's (x, y) over every
frame of every demo, the same for the three debris (each with its colour bar: visits
on a log scale), and the path of one demo's agent (light at the start, dark at the
end); one legend below says what the marks are. Positions come from ``states.npy``
(``state[:, 0:2]`` the robot, ``state[:, 2:8]`` three debris (x, y) pairs; see
``xmagical.SweepToTopEnv``), in world units with y pointing up to the goal.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: plots are files, there may be no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colorbar import Colorbar  # noqa: E402
from matplotlib.colors import ListedColormap, LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from xirl_core.config.fields import EMBODIMENTS  # noqa: E402
from xirl_core.data.dataset import VideoRecord, list_videos  # noqa: E402
from xirl_core.errors import DatasetError, XirlError  # noqa: E402
from xmagical.render import GOAL_BOUNDS  # noqa: E402

# The arena's walls are at +-1.1 (xmagical.physics.ARENA_HALF).
EXTENT = (-1.1, 1.1)
ROBOT_XY = slice(0, 2)
DEBRIS_XY = slice(2, 8)


def positions(records: list[VideoRecord]) -> tuple[np.ndarray, np.ndarray]:
    """All robot (N, 2) and debris (3N, 2) positions over the frames of ``records``."""
    robot, debris = [], []
    for record in records:
        states = record.load_states()
        if states is None:
            continue
        robot.append(states[:, ROBOT_XY])
        debris.append(states[:, DEBRIS_XY].reshape(-1, 2))
    empty = np.zeros((0, 2), np.float32)
    return (np.concatenate(robot) if robot else empty, np.concatenate(debris) if debris else empty)


def occupancy(xy: np.ndarray, bins: int) -> np.ndarray:
    """Visit counts on a bins x bins grid over the arena, indexed [row = y, col = x]."""
    counts, _, _ = np.histogram2d(xy[:, 1], xy[:, 0], bins=bins, range=[EXTENT, EXTENT])
    return counts


GOAL_COLOUR = "hotpink"
HEAT_MAP = "inferno"


def _arena_axes(ax: plt.Axes, title: str) -> None:
    # The goal zone spans the arena's width; its lower edge is the line to cross.
    ax.axhline(GOAL_BOUNDS[1], color=GOAL_COLOUR, linewidth=1.0, linestyle="--")
    ax.set_xlim(*EXTENT)
    ax.set_ylim(*EXTENT)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def _heat(ax: plt.Axes, xy: np.ndarray, bins: int, title: str) -> None:
    # A log scale: a few cells (the start pose) hold most visits and would wash out the
    # rest. Cells never visited are masked and drawn in the map's darkest colour.
    counts = np.ma.masked_equal(occupancy(xy, bins), 0)
    cmap = plt.get_cmap(HEAT_MAP).with_extremes(bad=plt.get_cmap(HEAT_MAP)(0.0))
    most = float(counts.max()) if counts.count() else 1.0
    image = ax.imshow(counts, origin="lower", extent=(*EXTENT, *EXTENT), cmap=cmap,
                      norm=LogNorm(vmin=1.0, vmax=max(most, 10.0)))  # fmt: skip
    bar = _colour_bar(ax, image, "visits per cell (log scale)")
    bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))  # 10, not 10^1
    _arena_axes(ax, title)


def _path(ax: plt.Axes, states: np.ndarray, title: str) -> None:
    robot = states[:, ROBOT_XY]
    debris = states[:, DEBRIS_XY].reshape(len(states), 3, 2)
    t = np.linspace(0.0, 1.0, len(robot))
    ax.plot(robot[:, 0], robot[:, 1], color="0.8", linewidth=0.8, zorder=1)
    dots = ax.scatter(robot[:, 0], robot[:, 1], c=t, cmap=_path_map(), vmin=0, vmax=1, s=8,
                      zorder=2)  # fmt: skip
    ax.scatter(*debris[0].T, marker="s", facecolors="none", edgecolors="0.4", s=25, zorder=3)
    ax.scatter(*debris[-1].T, marker="s", color="0.2", s=25, zorder=3)
    bar = _colour_bar(ax, dots, "agent's time in the demo")
    bar.set_ticks([0.0, 1.0], labels=["start", "end"])
    _arena_axes(ax, title)


def _path_map() -> ListedColormap:
    """Blues from a quarter up: its palest shades would hide the first points on white."""
    return ListedColormap(plt.get_cmap("Blues")(np.linspace(0.25, 1.0, 256)))


def _colour_bar(ax: plt.Axes, mappable: ScalarMappable, label: str) -> Colorbar:
    bar = ax.figure.colorbar(mappable, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label(label, fontsize=7)
    bar.ax.tick_params(labelsize=7)
    return bar


def _marks_legend() -> list[Line2D]:
    """What the marks mean, once for the whole figure."""
    return [
        Line2D([], [], color=GOAL_COLOUR, linestyle="--", label="goal zone's lower edge"),
        Line2D([], [], color="0.8", marker="o", markersize=4, markeredgewidth=0,
               markerfacecolor=_path_map()(0.6), label="agent's path"),
        Line2D([], [], marker="s", linestyle="", markerfacecolor="none",
               markeredgecolor="0.4", label="debris at the start"),
        Line2D([], [], marker="s", linestyle="", color="0.2", label="debris at the end"),
    ]  # fmt: skip


def heatmap_figure(by_emb: dict[str, list[VideoRecord]], bins: int, sample: int) -> plt.Figure:
    """One row per embodiment (agent heat map, debris heat map, demo ``sample``'s
    path), each panel with its colour bar and one legend of the marks below all rows.
    The caller closes it."""
    rows = len(by_emb)
    fig, axes = plt.subplots(rows, 3, figsize=(8.6, 2.6 * rows + 0.5), squeeze=False,
                             layout="constrained")  # fmt: skip
    for row, (emb, recs) in enumerate(by_emb.items()):
        robot, debris = positions(recs)
        _heat(axes[row, 0], robot, bins, "agent")
        _heat(axes[row, 1], debris, bins, "debris")
        chosen = recs[sample]
        _path(axes[row, 2], chosen.load_states(), f"demo {chosen.split}/{chosen.video_id}")
        axes[row, 0].set_ylabel(f"{emb}\n({len(recs)} demos)", fontsize=9)
    fig.legend(handles=_marks_legend(), loc="outside lower center", ncols=2, fontsize=8,
               frameon=False)  # fmt: skip
    return fig


def plot_dataset_heatmaps(
    dataset: Path,
    out: Path,
    *,
    split: str | None = None,
    bins: int = 64,
    sample: int = 0,
) -> Path:
    """Draw the figure for ``dataset`` into ``out`` (format from its extension); returns ``out``.

    ``sample`` picks which demo of each embodiment (in listing order) draws the path.
    Raises ``DatasetError`` when no video of the dataset has a ``states.npy``, or an
    embodiment has no demo ``sample``.
    """
    records = list_videos(dataset, split=split)
    by_emb: dict[str, list[VideoRecord]] = {}
    for record in records:
        if record.has_states:
            by_emb.setdefault(record.embodiment, []).append(record)
    known = {name: i for i, name in enumerate(EMBODIMENTS)}
    by_emb = dict(sorted(by_emb.items(), key=lambda kv: (known.get(kv[0], len(known)), kv[0])))
    if not by_emb:
        raise DatasetError(
            f"no states.npy in any video of {dataset}: heat maps need the per-frame states "
            "that xirl collect writes (datasets of frames only cannot be plotted)"
        )
    short = {emb: len(recs) for emb, recs in by_emb.items() if sample >= len(recs)}
    if short:  # a path of another demo than the one asked for would mislead
        counts = ", ".join(f"{emb} has {n}" for emb, n in short.items())
        raise DatasetError(
            f"sample {sample} is past the last demo with states ({counts}; the first is 0)"
        )
    fig = heatmap_figure(by_emb, bins, sample)
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120)
    except (OSError, ValueError) as exc:  # ValueError: an extension matplotlib cannot write
        raise XirlError(f"cannot write figure {out}: {exc}") from exc
    finally:
        plt.close(fig)
    return out
