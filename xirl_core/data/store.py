"""Where a collected demo lives on disk, and how it gets there without ever being half written.

PNG format (the layout of the original XIRL tools, plus our extras)::

    {root}/{split}/{embodiment}/{id}/0.png ... {T}.png
                                    /states.npy actions.npy rewards.npy demo.json

MP4 format: the frames are ``{root}/{split}/{embodiment}/{id}.mp4`` and the folder
``{id}/`` beside it holds only the ``.npy`` extras and ``demo.json``.

A demo is built in a hidden temporary folder next to its final place and renamed into
place when complete (for mp4 the folder first, then the video, which is the commit
point), so after a crash a demo is either complete or absent; stale temporary entries
are removed at the next run. Demos given up on (no success within the allowed
attempts) leave a small ``{root}/failed/{embodiment}/{id}.json`` so that a resumed
run does not spend the same attempts again.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xirl_core.config.fields import SPLITS
from xirl_core.data import codec
from xirl_core.data.rollout import Episode
from xirl_core.io import atomic_write_json, is_temp_name, temp_sibling
from xirl_core.registry import Registry

DEMO_JSON = "demo.json"
STATES_FILE = "states.npy"
ACTIONS_FILE = "actions.npy"
REWARDS_FILE = "rewards.npy"
FAILED_DIR = "failed"
FORMATS = Registry.of_names("format", ("png", "mp4"))


@dataclass(frozen=True)
class DemoInfo:
    """The small facts of one kept demo (its ``demo.json``); enough to rebuild a manifest."""

    embodiment: str
    index: int
    split: str
    attempts: int  # episodes run for this demo, the kept one included
    length: int  # T, steps; the demo has T + 1 frames
    solved: bool

    @property
    def video_id(self) -> str:
        return str(self.index)

    @property
    def num_frames(self) -> int:
        return self.length + 1

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "num_frames": self.num_frames}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DemoInfo:
        return cls(
            embodiment=str(data["embodiment"]),
            index=int(data["index"]),
            split=str(data["split"]),
            attempts=int(data["attempts"]),
            length=int(data["length"]),
            solved=bool(data["solved"]),
        )


@dataclass(frozen=True)
class FailedDemo:
    """A demo given up on after ``attempts`` unsolved episodes; nothing else was written."""

    embodiment: str
    index: int
    split: str
    attempts: int

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FailedDemo:
        return cls(
            embodiment=str(data["embodiment"]),
            index=int(data["index"]),
            split=str(data["split"]),
            attempts=int(data["attempts"]),
        )


class DemoStore:
    """The demos of one dataset folder in one format: paths, atomic writes, scans."""

    def __init__(self, root: Path, fmt: str) -> None:
        self.root = Path(root)
        self.fmt = FORMATS.canonical(fmt)

    # -- paths -------------------------------------------------------------------------
    def demo_dir(self, split: str, embodiment: str, index: int) -> Path:
        return self.root / split / embodiment / str(index)

    def video_path(self, split: str, embodiment: str, index: int) -> Path:
        return self.root / split / embodiment / f"{index}.mp4"

    def failed_path(self, embodiment: str, index: int) -> Path:
        return self.root / FAILED_DIR / embodiment / f"{index}.json"

    # -- state -------------------------------------------------------------------------
    def is_complete(self, split: str, embodiment: str, index: int) -> bool:
        """True when the demo was fully written (the rename of its last part happened)."""
        if not (self.demo_dir(split, embodiment, index) / DEMO_JSON).is_file():
            return False
        return self.fmt == "png" or self.video_path(split, embodiment, index).is_file()

    def is_failed(self, embodiment: str, index: int) -> bool:
        return self.failed_path(embodiment, index).is_file()

    def read_info(self, split: str, embodiment: str, index: int) -> DemoInfo:
        path = self.demo_dir(split, embodiment, index) / DEMO_JSON
        return DemoInfo.from_json(json.loads(path.read_text(encoding="utf-8")))

    def read_failed(self, embodiment: str, index: int) -> FailedDemo:
        path = self.failed_path(embodiment, index)
        return FailedDemo.from_json(json.loads(path.read_text(encoding="utf-8")))

    # -- writes ------------------------------------------------------------------------
    def write_demo(self, info: DemoInfo, episode: Episode) -> None:
        """Write a kept demo so that it appears complete or not at all."""
        final = self.demo_dir(info.split, info.embodiment, info.index)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = temp_sibling(final)
        try:
            tmp.mkdir()
            if self.fmt == "png":
                for t, frame in enumerate(episode.frames):
                    codec.write_png(tmp / f"{t}.png", frame)
            np.save(tmp / STATES_FILE, episode.states, allow_pickle=False)
            np.save(tmp / ACTIONS_FILE, episode.actions, allow_pickle=False)
            np.save(tmp / REWARDS_FILE, episode.rewards, allow_pickle=False)
            (tmp / DEMO_JSON).write_text(
                json.dumps(info.to_json(), indent=2, sort_keys=True) + "\n", encoding="utf-8"
            )
            if final.exists():  # an incomplete leftover (mp4: folder without its video)
                shutil.rmtree(final)
            os.rename(tmp, final)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        if self.fmt == "mp4":
            video = self.video_path(info.split, info.embodiment, info.index)
            tmp_video = temp_sibling(video, suffix=".mp4")
            try:
                codec.write_video(tmp_video, episode.frames)
                os.replace(tmp_video, video)
            finally:
                tmp_video.unlink(missing_ok=True)

    def write_failed(self, failed: FailedDemo) -> None:
        path = self.failed_path(failed.embodiment, failed.index)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, failed.to_json())

    def remove_stale_temps(self) -> int:
        """Delete temporary entries a crashed run left; returns how many were removed."""
        parents = [self.root]
        for top in (*SPLITS, FAILED_DIR):
            if (self.root / top).is_dir():
                parents += [p for p in (self.root / top).iterdir() if p.is_dir()]
        removed = 0
        for parent in parents:
            for entry in parent.iterdir():
                if not is_temp_name(entry.name):
                    continue
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry)
                else:
                    entry.unlink()
                removed += 1
        return removed

    # -- scans -------------------------------------------------------------------------
    def scan(self) -> tuple[list[DemoInfo], list[FailedDemo]]:
        """Every complete demo and every failure marker on disk, sorted by (embodiment, id)."""
        demos: list[DemoInfo] = []
        for split in SPLITS:
            split_dir = self.root / split
            if not split_dir.is_dir():
                continue
            for emb_dir in sorted(p for p in split_dir.iterdir() if p.is_dir()):
                for entry in emb_dir.iterdir():
                    if not entry.name.isdigit() or not entry.is_dir():
                        continue
                    if self.is_complete(split, emb_dir.name, int(entry.name)):
                        demos.append(self.read_info(split, emb_dir.name, int(entry.name)))
        failed: list[FailedDemo] = []
        failed_root = self.root / FAILED_DIR
        if failed_root.is_dir():
            for emb_dir in sorted(p for p in failed_root.iterdir() if p.is_dir()):
                for entry in emb_dir.glob("*.json"):
                    if entry.stem.isdigit():
                        failed.append(self.read_failed(emb_dir.name, int(entry.stem)))
        demos.sort(key=lambda d: (d.embodiment, d.index))
        failed.sort(key=lambda d: (d.embodiment, d.index))
        return demos, failed
