"""Decoded, resized frames of a dataset split, loaded once for the whole of pretraining.

Pretraining draws a few frames of a few videos per iteration, thousands of times;
decoding PNGs at every draw would cost more than the encoder. ``FrameCache.load``
decodes every video of the chosen embodiments once, resizes it with
``xirl_core.preprocess.resize_frames`` (so training frames are exactly the frames the
goal embedding and the reward see) and keeps it as uint8.

With ``cache_dir`` the resized frames are also written as one ``.npy`` per video
(atomically), so a rerun skips decoding; they are then opened memory-mapped, which
keeps a large dataset out of RAM until its pages are read. The folder is keyed by the
image size and by the dataset's generator settings (``dataset.json``), so a dataset
regenerated with other settings, or another size, never reads stale frames; each file's
name also carries a signature of its source files (names, sizes, modification times),
so a video replaced or edited in place is decoded again, and a cached file whose frame
count differs from the dataset's is redone.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from xirl_core.data.dataset import VideoRecord, list_videos
from xirl_core.data.manifest import read_manifest
from xirl_core.errors import DatasetError
from xirl_core.io import atomic_write_bytes, npy_bytes
from xirl_core.preprocess import resize_frames


@dataclass(frozen=True)
class CachedVideo:
    """One video's resized frames and, when the dataset has them, its env arrays."""

    frames: np.ndarray  # uint8 (num_frames, size, size, 3)
    embodiment: str
    split: str
    video_id: str
    rewards: np.ndarray | None = field(default=None, repr=False)  # (num_frames - 1,)
    states: np.ndarray | None = field(default=None, repr=False)  # (num_frames, D)

    @property
    def num_frames(self) -> int:
        return int(self.frames.shape[0])

    @property
    def length(self) -> int:
        """The length in steps, as everywhere in the dataset docs: frames - 1."""
        return self.num_frames - 1


@dataclass(frozen=True)
class FrameCache:
    """Every video of one split, resized to ``size``; ordered as ``list_videos``."""

    videos: tuple[CachedVideo, ...]
    size: int
    split: str
    embodiments: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.videos)

    def __getitem__(self, index: int) -> CachedVideo:
        return self.videos[index]

    @property
    def num_frames(self) -> np.ndarray:
        """Frame count of each video, int64 (len(self),)."""
        return np.array([v.num_frames for v in self.videos], dtype=np.int64)

    @classmethod
    def load(
        cls,
        root: Path,
        split: str,
        embodiments: Iterable[str] | None,
        size: int,
        cache_dir: Path | None = None,
        workers: int = 1,
        on_video: Callable[[VideoRecord], None] | None = None,
    ) -> FrameCache:
        """Decode (or read from ``cache_dir``) every video of ``split``.

        ``embodiments`` None takes every embodiment of the split; ``workers`` threads
        decode in parallel (OpenCV releases the GIL); ``on_video`` is called after each
        video, for progress bars.
        """
        records = list_videos(root, split, embodiments)
        if not records:
            raise DatasetError(f"no videos in {Path(root) / split} for {embodiments or 'any'}")
        folder = None if cache_dir is None else Path(cache_dir) / cache_key(root, size)

        def one(record: VideoRecord) -> CachedVideo:
            video = _load_video(record, size, folder)
            if on_video is not None:
                on_video(record)
            return video

        if workers > 1:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                videos = tuple(pool.map(one, records))
        else:
            videos = tuple(one(r) for r in records)
        present = tuple(dict.fromkeys(v.embodiment for v in videos))
        return cls(videos=videos, size=size, split=split, embodiments=present)


def cache_key(root: Path, size: int) -> str:
    """``{size}px-{hash of the generator settings}``: what a cached file depends on."""
    manifest = read_manifest(root)
    source = manifest["settings"] if manifest else {"root": str(Path(root).resolve())}
    digest = hashlib.sha256(json.dumps(source, sort_keys=True).encode()).hexdigest()[:12]
    return f"{size}px-{digest}"


def _load_video(record: VideoRecord, size: int, folder: Path | None) -> CachedVideo:
    frames = _cached_frames(record, size, folder)
    return CachedVideo(
        frames=frames,
        embodiment=record.embodiment,
        split=record.split,
        video_id=record.video_id,
        rewards=record.load_rewards(),
        states=record.load_states(),
    )


def _cached_frames(record: VideoRecord, size: int, folder: Path | None) -> np.ndarray:
    if folder is None:
        return resize_frames(record.load_frames(), size)
    parent = folder / record.split / record.embodiment
    path = parent / f"{record.video_id}-{source_signature(record)}.npy"
    if path.is_file():
        try:
            frames = np.load(path, mmap_mode="r", allow_pickle=False)
        except (OSError, ValueError):
            frames = None  # a damaged cache file: decode again below
        if frames is not None and _shape_matches(frames.shape, record, size):
            return frames
    frames = resize_frames(record.load_frames(), size)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, npy_bytes(frames))
        for stale in parent.glob(f"{record.video_id}-*.npy"):  # frames of an older source
            if stale != path:
                stale.unlink(missing_ok=True)
    except OSError:
        pass  # a read-only or full disk: the frames still serve this run, from memory
    return frames


def source_signature(record: VideoRecord) -> str:
    """A short hash of the video's source files' names, sizes and modification times."""
    files = (record.path,) if record.kind == "file" else record.frame_files
    digest = hashlib.sha256()
    for f in files:
        try:
            st = f.stat()
        except OSError as exc:
            raise DatasetError(f"cannot read {f}: {exc.strerror or exc}") from exc
        digest.update(f"{f.name}:{st.st_size}:{st.st_mtime_ns};".encode())
    return digest.hexdigest()[:12]


def _shape_matches(shape: Sequence[int], record: VideoRecord, size: int) -> bool:
    # A video file's declared frame count can differ from what decodes; its cached
    # frames are checked for size only.
    if record.kind == "file":
        return tuple(shape[1:]) == (size, size, 3)
    return tuple(shape) == (record.num_frames, size, size, 3)
