"""The XIRL paper's Fig. 2 for a dataset: where each embodiment's agent and debris went.

One row per embodiment, three panels: a heat map of the agent's (x, y) over every
frame of every demo, the same for the three debris, and the path of one demo's agent
(light at the start, dark at the end). Positions come from ``states.npy``
(``state[:, 0:2]`` the robot, ``state[:, 2:8]`` three debris (x, y) pairs; see
``xmagical.SweepToTopEnv``), in world units with y pointing up to the goal.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: plots are files, there may be no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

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


def _arena_axes(ax: plt.Axes, title: str) -> None:
    # The goal zone spans the arena's width; its lower edge is the line to cross.
    ax.axhline(GOAL_BOUNDS[1], color="hotpink", linewidth=1.0, linestyle="--")
    ax.set_xlim(*EXTENT)
    ax.set_ylim(*EXTENT)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def _heat(ax: plt.Axes, xy: np.ndarray, bins: int, title: str) -> None:
    # log1p: a few cells (the start pose) hold most visits and would wash out the rest.
    image = np.log1p(occupancy(xy, bins))
    ax.imshow(image, origin="lower", extent=(*EXTENT, *EXTENT), cmap="inferno")
    _arena_axes(ax, title)


def _path(ax: plt.Axes, states: np.ndarray, title: str) -> None:
    robot = states[:, ROBOT_XY]
    debris = states[:, DEBRIS_XY].reshape(len(states), 3, 2)
    t = np.linspace(0.25, 1.0, len(robot))  # 0.25: keep the first points visible
    ax.plot(robot[:, 0], robot[:, 1], color="0.8", linewidth=0.8, zorder=1)
    ax.scatter(robot[:, 0], robot[:, 1], c=t, cmap="Blues", vmin=0, vmax=1, s=8, zorder=2)
    ax.scatter(*debris[0].T, marker="s", facecolors="none", edgecolors="0.4", s=25, zorder=3)
    ax.scatter(*debris[-1].T, marker="s", color="0.2", s=25, zorder=3)
    _arena_axes(ax, title)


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
    rows = len(by_emb)
    fig, axes = plt.subplots(rows, 3, figsize=(7.5, 2.6 * rows), squeeze=False)
    for row, (emb, recs) in enumerate(by_emb.items()):
        robot, debris = positions(recs)
        _heat(axes[row, 0], robot, bins, "agent")
        _heat(axes[row, 1], debris, bins, "debris")
        chosen = recs[sample]
        _path(axes[row, 2], chosen.load_states(), f"demo {chosen.split}/{chosen.video_id}")
        axes[row, 0].set_ylabel(f"{emb}\n({len(recs)} demos)", fontsize=9)
    fig.tight_layout()
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120)
    except (OSError, ValueError) as exc:  # ValueError: an extension matplotlib cannot write
        raise XirlError(f"cannot write figure {out}: {exc}") from exc
    finally:
        plt.close(fig)
    return out
