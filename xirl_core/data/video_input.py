"""One video given on the command line: a video file or a folder of numbered frames.

The same two forms as a dataset's videos (``xirl_core.data.dataset``): a file
``.mp4`` / ``.avi`` / ``.webm``, whose extras (``rewards.npy``) live in the folder
``{stem}/`` beside it, or a folder of images ``0.png, 1.png, ...`` ordered by their
number, holding its extras itself. Every problem raises ``DatasetError`` with one line
that names the path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from xirl_core.data import codec
from xirl_core.data.store import REWARDS_FILE
from xirl_core.errors import DatasetError
from xirl_core.io import load_npy


@dataclass(frozen=True)
class VideoInput:
    """The frames of one video and, when its folder has them, the env's rewards."""

    path: Path
    name: str  # the file's stem or the folder's name
    frames: np.ndarray = field(repr=False)  # uint8 RGB (N, H, W, 3)
    env_rewards: np.ndarray | None = field(default=None, repr=False)  # float32 (N - 1,)
    fps: float | None = None  # what a video file declares; None for a folder of frames

    @property
    def num_frames(self) -> int:
        return len(self.frames)

    @property
    def frame_rate(self) -> float:
        """The rate to replay it at: a file's own, else the env's control rate, at which
        collect and train-rl take their frames."""
        return self.fps if self.fps is not None else float(codec.VIDEO_FPS)

    def env_reward_per_frame(self) -> np.ndarray | None:
        """The env reward at each frame, (N,): 0 at frame 0, ``rewards[t - 1]`` at t."""
        if self.env_rewards is None:
            return None
        return np.concatenate([np.zeros(1, np.float32), self.env_rewards.astype(np.float32)])


def load_video(path: Path | str) -> VideoInput:
    """Read a video file or a folder of numbered frames (and its ``rewards.npy``)."""
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"video not found: {path}")
    fps = None
    if path.is_dir():
        frames = _read_frame_folder(path)
        extras_dir: Path | None = path
        name = path.name
    elif path.suffix.lower() in codec.VIDEO_EXTENSIONS:
        frames = codec.read_video(path)
        fps = codec.video_fps(path)
        extras_dir = path.with_suffix("")
        name = path.stem
    else:
        raise DatasetError(
            f"not a video: {path} (expected a {'/'.join(codec.VIDEO_EXTENSIONS)} file "
            "or a folder of numbered frames 0.png, 1.png, ...)"
        )
    rewards = _read_rewards(extras_dir, len(frames)) if extras_dir.is_dir() else None
    return VideoInput(path=path, name=name, frames=frames, env_rewards=rewards, fps=fps)


def distinct_labels(paths: Sequence[Path]) -> list[str]:
    """Short names that tell ``paths`` apart: the last part of each path (a file without
    its extension), with as many parent folders as it takes; a bare number (a dataset's
    video id) keeps its parent, the embodiment: ``longstick/0``."""
    paths = [Path(p) for p in paths]
    parts = [
        (p.parent / p.stem).parts if p.suffix.lower() in codec.VIDEO_EXTENSIONS else p.parts
        for p in paths
    ]
    depth = 1
    longest = max((len(x) for x in parts), default=1)
    while depth < longest:
        labels = ["/".join(x[-depth:]) for x in parts]
        numeric = any(x[-depth:][0].isdigit() for x in parts if len(x) > depth)
        if len(set(labels)) == len(labels) and not numeric:
            break
        depth += 1
    return ["/".join(x[-depth:]) for x in parts]


# -- internals -------------------------------------------------------------------------
def _read_frame_folder(folder: Path) -> np.ndarray:
    files = sorted(
        (f for f in folder.iterdir() if f.is_file() and f.suffix.lower() in codec.IMAGE_EXTENSIONS),
        key=codec.frame_sort_key,
    )
    if not files:
        raise DatasetError(
            f"no frames in {folder} (expected numbered images 0.png, 1.png, ... "
            f"or a {'/'.join(codec.VIDEO_EXTENSIONS)} file)"
        )
    images = [codec.read_image(f) for f in files]
    shapes = sorted({img.shape for img in images})
    if len(shapes) != 1:
        raise DatasetError(f"frames of different sizes in {folder}: {shapes}")
    return np.stack(images)


def _read_rewards(folder: Path, num_frames: int) -> np.ndarray | None:
    path = folder / REWARDS_FILE
    if not path.is_file():
        return None
    try:
        rewards = load_npy(path)
    except (OSError, ValueError) as exc:
        raise DatasetError(f"cannot read {path}: {' '.join(str(exc).split())}") from exc
    steps = num_frames - 1
    if rewards.ndim == 0 or rewards.shape[0] != steps or rewards.size != steps:
        raise DatasetError(
            f"{path} has shape {rewards.shape}, expected ({steps},): one reward per step "
            f"of a video of {num_frames} frames"
        )
    if not np.issubdtype(rewards.dtype, np.number):
        raise DatasetError(f"{path} holds {rewards.dtype} values, expected numbers")
    return rewards.reshape(steps).astype(np.float32)
