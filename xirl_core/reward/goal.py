"""``embed_goal``: the goal embedding and the reward's scale, from a run's training videos.

Spec: Pipeline, step 3. g = mean over the training videos (train split, the run's
training embodiments) of phi(last frame); distance_scale = 1 / mean over the same
videos of ||phi(first frame) - g||_2. Frames go through ``preprocess_frames`` without
augmentation (the reference used augmented frames here: spec FIX).

Writes ``goal.npy`` (float32 (D,)) and ``reward.json`` into the run folder; the reward
model (``load_reward``) refuses a run without them, or whose checkpoint changed since.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core.data import frames as codec
from xirl_core.data.dataset import VideoRecord, list_videos
from xirl_core.data.manifest import read_manifest
from xirl_core.errors import DatasetError, RewardError
from xirl_core.io import atomic_write_bytes, atomic_write_json, npy_bytes
from xirl_core.preprocess import resize_frames
from xirl_core.reward.distances import DISTANCES
from xirl_core.train import run_folder as rf

GOAL_FILE = "goal.npy"
REWARD_FILE = "reward.json"
REWARD_VERSION = 1


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def embed_goal(
    run_dir: Path,
    data_root: Path | None = None,
    distance: str = "l2",
    device: str | torch.device = "cpu",
    batch_size: int = 256,
) -> dict[str, Any]:
    """Embed the goal of ``run_dir``; returns what it wrote to ``reward.json``.

    ``data_root`` defaults to the dataset the run was trained on (its metadata).
    """
    run = Path(run_dir)
    if distance not in DISTANCES:
        raise RewardError(f"unknown distance {distance!r}; known: {', '.join(DISTANCES)}")
    metadata = rf.load_metadata(run)
    root = Path(data_root) if data_root is not None else Path(metadata["dataset"])
    embodiments = metadata["embodiments"]
    records = list_videos(root, "train", embodiments)
    if not records:
        raise DatasetError(f"no training videos of {embodiments} in {root / 'train'}")
    checkpoint = rf.latest_checkpoint(run)
    if checkpoint is None:
        raise RewardError(f"{run} has no checkpoint yet: train it with `xirl pretrain`")
    embedder = rf.load_embedder(run, device)
    pairs = np.stack([_first_and_last(r, embedder.image_size) for r in records])
    first = embedder.embed(pairs[:, 0], batch_size)
    goal = embedder.embed(pairs[:, 1], batch_size).mean(dim=0)
    mean_distance = float(DISTANCES["l2"](first, goal).mean())
    if not mean_distance > 0.0:
        raise RewardError(
            f"the first frames of {run}'s training videos embed onto their goal "
            "(mean distance 0): the encoder is degenerate, no reward scale exists"
        )
    info = {
        "version": REWARD_VERSION,
        "distance": distance,
        "distance_scale": 1.0 / mean_distance,
        "mean_first_frame_distance": mean_distance,
        "render_size": _render_size(root, records[0]),
        "image_size": embedder.image_size,
        "embedding_dim": embedder.embedding_dim,
        "num_videos": len(records),
        "embodiments": embodiments,
        "dataset": str(root.resolve()),
        "goal_file": GOAL_FILE,
        "checkpoint": checkpoint.relative_to(run).as_posix(),
        "checkpoint_sha256": file_sha256(checkpoint),
    }
    atomic_write_bytes(run / GOAL_FILE, npy_bytes(goal.cpu().numpy().astype(np.float32)))
    atomic_write_json(run / REWARD_FILE, info)
    return info


def _first_and_last(record: VideoRecord, size: int) -> np.ndarray:
    """uint8 (2, size, size, 3): the first and last frames, resized with the shared
    helper (a frame folder decodes only those two files)."""
    if record.kind == "frames":
        pair = np.stack([codec.read_image(record.frame_files[i]) for i in (0, -1)])
    else:
        pair = record.load_frames()[[0, -1]]
    return resize_frames(pair, size)


def _render_size(root: Path, record: VideoRecord) -> int | list[int]:
    """The dataset's frame size: its manifest's ``settings.image_size``, else the frames'."""
    manifest = read_manifest(root)
    if manifest and isinstance(manifest["settings"].get("image_size"), int):
        return int(manifest["settings"]["image_size"])
    if record.kind == "frames":
        h, w = codec.read_image(record.frame_files[0]).shape[:2]
    else:
        h, w = record.load_frames().shape[1:3]
    return int(h) if h == w else [int(h), int(w)]
