"""Image and video codecs for uint8 RGB frames (OpenCV, which works in BGR).

Every conversion between OpenCV's BGR and our RGB happens in this module and nowhere
else, so the channel order cannot be swapped twice or forgotten.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from xirl_core.errors import DatasetError

IMAGE_EXTENSIONS: tuple[str, ...] = (".png", ".jpg", ".jpeg")
VIDEO_EXTENSIONS: tuple[str, ...] = (".mp4", ".avi", ".webm")
MP4_FOURCC = "mp4v"
# The env's control rate (xmagical.physics.CONTROL_HZ: 8 steps per simulated second):
# the rate of the videos collect and train-rl write, and of a dataset's frame folders.
VIDEO_FPS = 8

# FFmpeg's own log (AV_LOG_QUIET, read when OpenCV first opens a video): a damaged or
# empty file would print "moov atom not found" before the one error line that says so.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")


def frame_sort_key(path: Path) -> tuple[int, int, str]:
    """Numeric order of frame files by stem (2.png before 10.png), as XIRL's tools do."""
    stem = path.stem
    return (0, int(stem), stem) if stem.isdigit() else (1, 0, stem)


def write_png(path: Path, frame: np.ndarray) -> None:
    """Write one RGB frame; raises OSError when OpenCV cannot write the file."""
    if not cv2.imwrite(str(path), cv2.cvtColor(_check_rgb(frame), cv2.COLOR_RGB2BGR)):
        raise OSError(f"cannot write image {path}")


def read_image(path: Path) -> np.ndarray:
    """One image file as uint8 RGB (H, W, 3)."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"cannot read image (missing or corrupt): {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_video(path: Path, frames: Iterable[np.ndarray], fps: float = VIDEO_FPS) -> int:
    """Encode RGB frames with the mp4v codec; returns the number of frames written.

    The container follows ``path``'s extension, so temporary names must keep it.
    """
    writer: cv2.VideoWriter | None = None
    count = 0
    try:
        for frame in frames:
            frame = _check_rgb(frame)
            if writer is None:
                h, w = frame.shape[:2]
                fourcc = cv2.VideoWriter_fourcc(*MP4_FOURCC)
                writer = cv2.VideoWriter(str(path), fourcc, float(fps), (w, h))
                if not writer.isOpened():
                    raise OSError(f"OpenCV cannot open a {MP4_FOURCC} video writer for {path}")
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            count += 1
    finally:
        if writer is not None:
            writer.release()
    if count == 0:
        raise ValueError(f"no frames to write to {path}")
    return count


def read_video(path: Path) -> np.ndarray:
    """Decode every frame of a video file as uint8 RGB (T, H, W, 3)."""
    cap = cv2.VideoCapture(str(path))
    frames = []
    try:
        if not cap.isOpened():
            raise DatasetError(f"cannot open video (missing or corrupt): {path}")
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    finally:
        cap.release()
    if not frames:
        raise DatasetError(f"video has no readable frames: {path}")
    return np.stack(frames)


def video_fps(path: Path) -> float | None:
    """The frame rate the container declares; None when it declares none (0 or NaN)."""
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise DatasetError(f"cannot open video (missing or corrupt): {path}")
        fps = float(cap.get(cv2.CAP_PROP_FPS))
    finally:
        cap.release()
    return fps if math.isfinite(fps) and fps > 0 else None


def count_video_frames(path: Path) -> int:
    """The frame count the container declares (cheap: decodes nothing)."""
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise DatasetError(f"cannot open video (missing or corrupt): {path}")
        return max(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), 0)
    finally:
        cap.release()


def _check_rgb(frame: np.ndarray) -> np.ndarray:
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"expected a uint8 (H, W, 3) frame, got {frame.dtype} {frame.shape}")
    return frame
