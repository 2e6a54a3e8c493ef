"""The learned reward of some videos over time (XIRL paper, Fig. 6), and a reward overlay.

``plot_rewards(run, videos, out)`` draws one line per video of ``load_reward(run)``
on every frame; when a video's folder holds ``rewards.npy`` its env reward is drawn in
a second panel below (env reward at frame t = ``rewards[t - 1]``, 0 at frame 0).
``overlay=`` also writes the (single) video with its reward curve growing under each
frame. Every output is rendered under a temporary name beside it and renamed into
place only when all of them are complete, so a failure leaves no half-written file.

The helpers at the bottom (run and output checks, the staged write) are shared by the
other run figures (``alignment_video``, ``embedding_plots``).
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: plots are files, there may be no display
import cv2  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402

from xirl_core import run_folder as rf  # noqa: E402
from xirl_core.data import codec  # noqa: E402
from xirl_core.data.video_input import VideoInput, distinct_labels, load_video  # noqa: E402
from xirl_core.devices import resolve_device  # noqa: E402
from xirl_core.errors import RunError, XirlError  # noqa: E402
from xirl_core.folder_kinds import PRETRAINING_RUN  # noqa: E402
from xirl_core.io import check_writable, temp_sibling  # noqa: E402
from xirl_core.reward import RewardModel, load_reward  # noqa: E402

BATCH_FRAMES = 256
DPI = 120
VIDEO_OUT_EXTENSIONS: tuple[str, ...] = (".mp4", ".avi")  # what the mp4v writer can hold
MAX_FPS = 1000  # beyond it a player shows nothing more
OVERLAY_MIN_WIDTH = 256  # small frames are enlarged (nearest) so the curve stays legible
CURVE_RGB = (255, 200, 40)
AXIS_RGB = (110, 110, 110)
TEXT_RGB = (235, 235, 235)
FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class RewardCurve:
    """What is drawn for one video: the learned reward and the env reward per frame."""

    label: str
    path: Path
    learned: np.ndarray = field(repr=False)  # float32 (N,)
    env: np.ndarray | None = field(default=None, repr=False)  # float32 (N,), or None


def learned_rewards(
    model: RewardModel, frames: np.ndarray, batch: int = BATCH_FRAMES
) -> np.ndarray:
    """``model`` on every frame, ``batch`` frames per call: float32 (N,)."""
    parts = [model(frames[i : i + batch]) for i in range(0, len(frames), batch)]
    return np.concatenate(parts).astype(np.float32) if parts else np.zeros(0, np.float32)


def reward_curves(
    model: RewardModel, videos: Sequence[VideoInput], batch: int = BATCH_FRAMES
) -> list[RewardCurve]:
    """One ``RewardCurve`` per video, labelled so that the videos can be told apart."""
    labels = distinct_labels([v.path for v in videos])
    return [
        RewardCurve(
            label, v.path, learned_rewards(model, v.frames, batch), v.env_reward_per_frame()
        )
        for label, v in zip(labels, videos, strict=True)
    ]


def reward_figure(curves: Sequence[RewardCurve], title: str = "learned reward") -> plt.Figure:
    """The figure: the learned rewards on top, the env rewards (if any) below, one colour
    per video in both panels. The caller closes it."""
    with_env = [c for c in curves if c.env is not None]
    rows = 2 if with_env else 1
    fig, axes = plt.subplots(rows, 1, figsize=(7.0, 2.8 * rows + 0.4), sharex=True, squeeze=False)
    colours = plt.get_cmap("tab10")
    top = axes[0, 0]
    for i, curve in enumerate(curves):
        top.plot(
            np.arange(len(curve.learned)), curve.learned, color=colours(i % 10), label=curve.label
        )
    top.set_title(title, fontsize=10)
    top.set_ylabel("learned reward")
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="best")
    if with_env:
        bottom = axes[1, 0]
        for i, curve in enumerate(curves):
            if curve.env is not None:
                t = np.arange(len(curve.env))
                bottom.plot(t, curve.env, color=colours(i % 10), label=curve.label)
        bottom.set_title("env reward (rewards.npy)", fontsize=10)
        bottom.set_ylabel("env reward")
        bottom.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("frame")
    fig.tight_layout()
    return fig


def overlay_frames(
    frames: np.ndarray, rewards: np.ndarray, min_width: int = OVERLAY_MIN_WIDTH
) -> Iterator[np.ndarray]:
    """Each frame (enlarged to at least ``min_width``) above a panel where the reward
    curve grows up to that frame, with a marker and the value at the current frame.
    The panel's y axis is labelled at its ends with the lowest and highest reward of
    the video, as a plot's axis is, so the curve's height reads as a value."""
    n, h, w = frames.shape[:3]
    if len(rewards) != n:
        raise ValueError(f"{len(rewards)} rewards for {n} frames")
    scale = max(1, math.ceil(min_width / w))
    fw, fh = w * scale, h * scale
    out_w = fw + fw % 2  # even sizes: some encoders refuse odd ones
    panel_h = max(72, out_w // 3)
    panel_h += panel_h % 2
    out_h = fh + panel_h + (fh + panel_h) % 2
    thick = max(1, out_w // 220)
    font_scale = max(0.35, out_w / 700)
    margin, text_h = 8 + 2 * thick, int(22 * font_scale / 0.35)

    lo, hi = float(np.min(rewards)), float(np.max(rewards))
    decimals = axis_decimals(lo, hi)
    ends = [(f"{hi:.{decimals}f}", "top"), (f"{lo:.{decimals}f}", "bottom")]
    if ends[0][0] == ends[1][0]:  # a flat curve: one value, at its height
        ends = [(ends[0][0], "middle")]
    label_w = max(cv2.getTextSize(text, FONT, font_scale, 1)[0][0] for text, _ in ends)
    left = margin + label_w + 4
    xs = left + (np.arange(n) / max(n - 1, 1)) * (out_w - margin - left)
    top, bottom = text_h + margin // 2, panel_h - margin
    if hi - lo > 1e-12:
        ys = bottom - (rewards.astype(np.float64) - lo) / (hi - lo) * (bottom - top)
    else:
        ys = np.full(n, (top + bottom) / 2.0)
    points = np.stack([xs, ys], axis=1).round().astype(np.int32)

    panel = np.full((panel_h, out_w, 3), 20, np.uint8)
    cv2.line(panel, (left, bottom), (out_w - margin, bottom), AXIS_RGB, 1, cv2.LINE_AA)
    cv2.line(panel, (left, top), (left, bottom), AXIS_RGB, 1, cv2.LINE_AA)
    heights = {"top": top, "bottom": bottom, "middle": round((top + bottom) / 2)}
    for text, where in ends:
        (tw, th), _ = cv2.getTextSize(text, FONT, font_scale, 1)
        y = heights[where]
        cv2.line(panel, (left - 3, y), (left, y), AXIS_RGB, 1, cv2.LINE_AA)
        cv2.putText(panel, text, (left - 4 - tw, min(y + th // 2, panel_h - 2)), FONT,
                    font_scale, AXIS_RGB, 1, cv2.LINE_AA)  # fmt: skip
    for t in range(n):
        canvas = np.zeros((out_h, out_w, 3), np.uint8)
        big = (
            frames[t]
            if scale == 1
            else cv2.resize(frames[t], (fw, fh), interpolation=cv2.INTER_NEAREST)
        )
        canvas[:fh, :fw] = big
        below = panel.copy()
        if t > 0:
            cv2.polylines(
                below, [points[: t + 1].reshape(-1, 1, 2)], False, CURVE_RGB, thick, cv2.LINE_AA
            )
        cv2.circle(
            below, tuple(int(v) for v in points[t]), 2 + 2 * thick, CURVE_RGB, -1, cv2.LINE_AA
        )
        label = f"frame {t}  learned reward {float(rewards[t]):.{decimals + 1}f}"
        cv2.putText(below, label, (margin, text_h - 4), FONT, font_scale, TEXT_RGB, 1, cv2.LINE_AA)
        canvas[fh : fh + panel_h] = below
        yield canvas


def axis_decimals(lo: float, hi: float) -> int:
    """Decimals that tell ``lo`` from ``hi`` without noise: two significant digits of
    their difference (0.49 -> 2: -0.62 and -0.13), 2 for a flat curve."""
    span = hi - lo
    if not span > 1e-12:
        return 2
    return int(min(6, max(0, 1 - math.floor(math.log10(span)))))


def plot_rewards(
    run: Path | str,
    videos: Sequence[Path | str],
    out: Path | str,
    *,
    overlay: Path | str | None = None,
    device: str = "cpu",
    batch: int = BATCH_FRAMES,
    fps: float | None = None,
) -> list[Path]:
    """Draw the reward plot of ``videos`` into ``out`` (and the overlay video of the one
    video into ``overlay``, at ``fps`` or else the video's own rate, so that it plays
    as long as its source); returns the paths written, the figure first."""
    out = Path(out)
    if not videos:
        raise XirlError("no video given: name at least one video file or frame folder")
    if overlay is not None and len(videos) != 1:
        raise XirlError(
            f"--overlay draws one video: give exactly one VIDEO with it (got {len(videos)})"
        )
    check_figure_path(out)
    check_fps(fps)
    outputs = [out]
    if overlay is not None:
        overlay = Path(overlay)
        check_video_path(overlay)
        outputs.append(overlay)
    torch_device = parse_device(device)
    inputs = [load_video(v) for v in videos]
    check_run(run)
    model = load_reward(Path(run), torch_device)
    curves = reward_curves(model, inputs, batch)
    fig = reward_figure(curves, f"learned reward of {Path(run).name or run}")
    try:
        with staged(*outputs) as temps:
            save_figure(fig, temps[0], out)
            if overlay is not None:
                frames = overlay_frames(inputs[0].frames, curves[0].learned)
                rate = fps if fps is not None else inputs[0].frame_rate
                write_video_file(temps[1], overlay, frames, rate)
    finally:
        plt.close(fig)
    return outputs


# -- shared by the run figures ---------------------------------------------------------
def check_run(run: Path | str) -> Path:
    """``run`` is a pretraining run folder (has its config.yaml), else ``RunError``."""
    run = Path(run)
    if not run.exists():
        raise RunError(f"run folder not found: {run}")
    if not run.is_dir():
        raise RunError(f"not a pretraining run (not a folder): {run}")
    rf.read_config(run, PRETRAINING_RUN)
    return run


def parse_device(name: str) -> torch.device:
    """cpu, cuda, cuda:N or auto; anything else is one ``XirlError`` line."""
    if name not in ("auto", "cpu", "cuda") and not (
        name.startswith("cuda:") and name[5:].isdigit()
    ):
        raise XirlError(f"unknown device {name!r}; allowed: cpu, cuda, cuda:N, auto")
    return resolve_device(name)


def check_figure_path(path: Path) -> None:
    """``path``'s extension is a format matplotlib writes (png, pdf, svg...), and its
    folder can be written (``check_writable``)."""
    formats = FigureCanvasAgg.get_supported_filetypes()
    if path.suffix.lstrip(".").lower() not in formats:
        raise XirlError(
            f"cannot write figure {path}: unknown image extension {path.suffix or '(none)'!r}; "
            f"use one of {', '.join('.' + f for f in sorted(formats))}"
        )
    check_writable(path, "figure")


def check_video_path(path: Path) -> None:
    """``path`` is an .mp4 name in a folder that can be written (``check_writable``)."""
    if path.suffix.lower() not in VIDEO_OUT_EXTENSIONS:
        raise XirlError(
            f"cannot write video {path}: use a {' or '.join(VIDEO_OUT_EXTENSIONS)} file name"
        )
    check_writable(path, "video")


@contextlib.contextmanager
def staged(*outs: Path) -> Iterator[list[Path]]:
    """Temporary names beside ``outs`` (extensions kept: OpenCV and matplotlib choose the
    format from them); renamed onto ``outs`` when the block succeeds, removed otherwise."""
    temps: list[Path] = []
    try:
        for out in outs:
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise XirlError(f"cannot create the folder of {out}: {exc}") from exc
            temps.append(temp_sibling(out, out.suffix))
        yield temps
        for tmp, out in zip(temps, outs, strict=True):
            try:
                os.replace(tmp, out)
            except OSError as exc:
                raise XirlError(f"cannot write {out}: {exc}") from exc
    finally:
        for tmp in temps:
            tmp.unlink(missing_ok=True)


def save_figure(fig: plt.Figure, tmp: Path, out: Path) -> None:
    try:
        fig.savefig(tmp, dpi=DPI)
    except (OSError, ValueError, ImportError) as exc:  # ImportError: a format needing PIL
        raise XirlError(f"cannot write figure {out}: {' '.join(str(exc).split())}") from exc


def check_fps(fps: float | None) -> None:
    """``--fps``, when given, is a positive, finite number of frames per second."""
    if fps is not None and not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise XirlError(f"--fps must be above 0 and at most {MAX_FPS} frames per second, got {fps}")


def write_video_file(tmp: Path, out: Path, frames: Iterator[np.ndarray], fps: float) -> int:
    try:
        return codec.write_video(tmp, frames, fps)
    except (OSError, ValueError, cv2.error) as exc:
        raise XirlError(f"cannot write video {out}: {' '.join(str(exc).split())}") from exc
