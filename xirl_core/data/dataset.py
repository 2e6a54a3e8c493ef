"""Read a video dataset: ``{root}/{split}/{embodiment}/{video}``, videos of frames.

A video is either a folder of numbered images (``0.png, 1.png, ...``, ordered by the
number, as the original XIRL tools write and read them) or a video file (``.mp4``,
``.avi``, ``.webm``). The per-step arrays ``states.npy``, ``actions.npy`` and
``rewards.npy`` that ``xirl collect`` adds are optional: they live in the frame folder,
or for a video file ``{id}.mp4`` in the folder ``{id}/`` beside it. Datasets made by
the original tools (frames only) therefore read too.

Listing is cheap (it counts frames but decodes nothing); frames and arrays are loaded
only when asked for. Every problem raises ``DatasetError`` with a one-line message
that names the path.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from xirl_core.config.fields import SPLITS
from xirl_core.data import codec
from xirl_core.data.store import ACTIONS_FILE, REWARDS_FILE, STATES_FILE
from xirl_core.errors import DatasetError
from xirl_core.io import load_npy


@dataclass(frozen=True)
class VideoRecord:
    """One video of a dataset; ``load_*`` read its content on demand."""

    path: Path  # the frame folder, or the video file
    embodiment: str
    split: str
    video_id: str
    num_frames: int
    kind: Literal["frames", "file"]
    extras_dir: Path | None  # where states.npy & co. would be; None: there is no such folder
    frame_files: tuple[Path, ...] = field(default=(), repr=False)  # kind "frames" only

    def load_frames(self) -> np.ndarray:
        """All frames as uint8 RGB, shape (T + 1, H, W, 3)."""
        return load_frames(self)

    def has_extra(self, name: str) -> bool:
        return self.extras_dir is not None and (self.extras_dir / name).is_file()

    @property
    def has_states(self) -> bool:
        return self.has_extra(STATES_FILE)

    def load_states(self) -> np.ndarray | None:
        """(T + 1, D) float32 state vectors, one per frame; None when absent."""
        return self._load_extra(STATES_FILE, self.num_frames)

    def load_actions(self) -> np.ndarray | None:
        """(T, A) float32 actions, one per step; None when absent."""
        return self._load_extra(ACTIONS_FILE, self.num_frames - 1)

    def load_rewards(self) -> np.ndarray | None:
        """(T,) float32 rewards, one per step; None when absent."""
        return self._load_extra(REWARDS_FILE, self.num_frames - 1)

    def _load_extra(self, name: str, rows: int) -> np.ndarray | None:
        if not self.has_extra(name):
            return None
        path = self.extras_dir / name  # type: ignore[operator]
        try:
            array = load_npy(path)
        except (OSError, ValueError) as exc:
            raise DatasetError(f"cannot read {path}: {exc}") from exc
        if array.ndim == 0 or array.shape[0] != rows:
            raise DatasetError(
                f"{path} has shape {array.shape}, expected {rows} rows "
                f"for a video of {self.num_frames} frames"
            )
        return array


def list_splits(root: Path) -> list[str]:
    """The splits (train, valid) present in ``root``."""
    root = _check_root(root)
    return [s for s in SPLITS if (root / s).is_dir()]


def list_embodiments(root: Path, split: str) -> list[str]:
    """Embodiment folders of one split, sorted by name."""
    split_dir = _split_dir(_check_root(root), split)
    return sorted(p.name for p in split_dir.iterdir() if p.is_dir() and not _hidden(p))


def list_videos(
    root: Path,
    split: str | None = None,
    embodiments: Iterable[str] | None = None,
) -> list[VideoRecord]:
    """Every video of ``split`` (default: each split present), optionally only some
    embodiments; ordered by split, embodiment, then numeric video id."""
    root = _check_root(root)
    if split is None:
        splits = list_splits(root)
        if not splits:
            raise DatasetError(f"no {' or '.join(f'{s}/' for s in SPLITS)} folder in {root}")
    else:
        splits = [split]
    wanted = None if embodiments is None else list(embodiments)
    records: list[VideoRecord] = []
    for s in splits:
        present = list_embodiments(root, s)
        for emb in wanted or []:
            if emb not in present:
                raise DatasetError(
                    f"embodiment {emb!r} not found in {root / s} (has: {', '.join(present)})"
                )
        for emb in wanted or present:
            records += _videos_of(root / s / emb, emb, s)
    return records


def load_frames(record: VideoRecord) -> np.ndarray:
    """The frames of ``record`` as uint8 RGB, shape (T + 1, H, W, 3)."""
    if record.kind == "file":
        return codec.read_video(record.path)
    images = [codec.read_image(p) for p in record.frame_files]
    shapes = {img.shape for img in images}
    if len(shapes) != 1:
        raise DatasetError(f"frames of different sizes in {record.path}: {sorted(shapes)}")
    return np.stack(images)


# -- helpers ---------------------------------------------------------------------------
def _hidden(path: Path) -> bool:
    return path.name.startswith(".")


def _check_root(root: Path) -> Path:
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset folder not found: {root}")
    return root


def _split_dir(root: Path, split: str) -> Path:
    path = root / split
    if not path.is_dir():
        have = [s for s in SPLITS if (root / s).is_dir()]
        raise DatasetError(
            f"split {split!r} not found in {root} (has: {', '.join(have) or 'no split'})"
        )
    return path


def _video_sort_key(record: VideoRecord) -> tuple[int, int, str]:
    return codec.frame_sort_key(Path(record.video_id))


def _videos_of(emb_dir: Path, embodiment: str, split: str) -> list[VideoRecord]:
    entries = [p for p in emb_dir.iterdir() if not _hidden(p)]
    files = {
        p.stem: p for p in entries if p.is_file() and p.suffix.lower() in codec.VIDEO_EXTENSIONS
    }
    records = []
    for stem, path in files.items():
        n = codec.count_video_frames(path)
        if n == 0:
            raise DatasetError(f"video has no frames: {path}")
        extras = emb_dir / stem
        records.append(
            VideoRecord(
                path=path,
                embodiment=embodiment,
                split=split,
                video_id=stem,
                num_frames=n,
                kind="file",
                extras_dir=extras if extras.is_dir() else None,
            )
        )
    for folder in (p for p in entries if p.is_dir() and p.name not in files):
        frame_files = tuple(
            sorted(
                (f for f in folder.iterdir() if f.suffix.lower() in codec.IMAGE_EXTENSIONS),
                key=codec.frame_sort_key,
            )
        )
        if not frame_files:
            raise DatasetError(f"video has no frames: {folder}")
        records.append(
            VideoRecord(
                path=folder,
                embodiment=embodiment,
                split=split,
                video_id=folder.name,
                num_frames=len(frame_files),
                kind="frames",
                extras_dir=folder,
                frame_files=frame_files,
            )
        )
    return sorted(records, key=_video_sort_key)
