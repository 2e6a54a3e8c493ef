"""A picture of the scene check: every hand-placed scene with the reward it gets.

A row per body, a tile per scene (its mirror image's reward beside its own), the
unfinished scenes first, then the finished ones under a green bar. The worst finished
and the best unfinished scene are framed (red when the margin is negative, green when
positive), so what the reward prefers to finishing is seen at a glance.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: plots are files, there may be no display
import matplotlib.pyplot as plt  # noqa: E402

import xmagical  # noqa: E402
from xirl_core.evaluation.scenes import MIRRORED, check_scenes  # noqa: E402
from xirl_core.reward import load_reward  # noqa: E402
from xirl_core.viz.reward_plots import (  # noqa: E402
    check_figure_path,
    check_run,
    parse_device,
    save_figure,
    staged,
)

GOOD, BAD = "#1b9e77", "#d95f02"


def plot_scenes(
    run: Path, out: Path, embodiments: list[str] | None = None, device: str = "cpu"
) -> Path:
    """Scores the scenes with the run's reward and draws them into ``out``."""
    run, out = check_run(run), Path(out)
    check_figure_path(out)
    reward = load_reward(run, parse_device(device))
    bodies = embodiments or list(xmagical.EMBODIMENT_NAMES)
    report = check_scenes(reward, bodies, keep_frames=True)
    names = [s["name"] for s in report[bodies[0]]["scenes"]]
    for entry in report.values():  # a body that lacks a scene leaves its tile empty
        names += [s["name"] for s in entry["scenes"] if s["name"] not in names]
    shown = [n for n in names if not n.endswith(MIRRORED)]
    fig, axes = plt.subplots(
        len(bodies), len(shown), figsize=(1.3 * len(shown), 1.6 * len(bodies) + 0.6), squeeze=False
    )
    for row, body in zip(axes, bodies, strict=True):
        entry = report[body]
        by_name = {s["name"]: s for s in entry["scenes"]}
        margin = entry["finish_margin"]
        framed = {entry["worst_finished"]["name"], entry["best_unfinished"]["name"]}
        for ax, name in zip(row, shown, strict=True):
            ax.set_xticks([])
            ax.set_yticks([])
            scene, twin = by_name.get(name), by_name.get(name + MIRRORED)
            if scene is None:
                ax.set_axis_off()
                continue
            ax.imshow(scene["frame"])
            values = " / ".join(f"{s['reward']:+.2f}" for s in (scene, twin) if s is not None)
            heading = f"{textwrap.fill(name, 16)}\n" if ax in axes[0] else ""
            ax.set_title(heading + values, fontsize=6.5)
            marked = name in framed or (twin is not None and twin["name"] in framed)
            colour = (GOOD if margin > 0 else BAD) if marked else "0.8"
            for spine in ax.spines.values():
                spine.set_edgecolor(colour)
                spine.set_linewidth(3 if marked else 0.5)
            if scene["finished"]:
                ax.set_xlabel("finished", fontsize=6, color=GOOD)
        row[0].set_ylabel(f"{body}\nmargin {margin:+.3f}", fontsize=8)
    fig.suptitle(
        f"{run.name}: reward of hand-placed scenes (scene / its mirror image); framed: the "
        "worst finished and the best unfinished",
        fontsize=9,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    with staged(out) as (tmp,):
        save_figure(fig, tmp, out)
    plt.close(fig)
    return out
