"""``embed_goal``: what a run's reward needs, from its training videos.

Step 3 of the pipeline (docs/design/method.md). The first and last frames of every
training video (train split, the run's training embodiments) go through
``preprocess_frames`` without augmentation (the reference used augmented frames here, a
defect we correct) and the run's encoder; the run's reward kind
(``Algorithm.reward_kind``, ``REWARD_KINDS``) makes its files from them: for the
distance-to-goal reward, g = mean phi(last frame) in ``goal.npy`` and
distance_scale = 1 / mean ||phi(first frame) - g||_2, refused when that mean is ~0
against ||g|| (a collapsed encoder: the scale would only blow up rounding noise) unless
forced; the goal classifier needs nothing embedded and only records its probabilities
on those frames.

Writes ``reward.json`` (the kind, its settings, the render size, and the checkpoint it
was made from with its sha256) into the run folder; ``load_reward`` refuses a run
without it, or whose checkpoint changed since. A run that ``xirl pretrain`` is still
training is refused: its goal would be of a checkpoint about to be replaced.
``checkpoint_reward`` makes the same reward of any kept checkpoint, in memory only, so
that a checkpoint of a run still training can be scored (``xirl eval-alignment
--checkpoint``) without touching the run.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.algos import ALGORITHMS
from xirl_core.data import codec
from xirl_core.data.dataset import VideoRecord, list_videos
from xirl_core.data.manifest import read_manifest
from xirl_core.errors import DatasetError, RewardError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.folder_lock import check_unlocked
from xirl_core.io import atomic_write_json, file_sha256
from xirl_core.models.embedder import Embedder
from xirl_core.preprocess import resize_frames
from xirl_core.reward.files import GOAL_FILE, REWARD_FILE, REWARD_VERSION
from xirl_core.reward.model import REWARD_KINDS, RewardModel, recorded_render_size

__all__ = [
    "GOAL_FILE",
    "REWARD_FILE",
    "checkpoint_reward",
    "describe_reward",
    "embed_goal",
    "file_sha256",
]


def embed_goal(
    run_dir: Path,
    data_root: Path | None = None,
    distance: str | None = None,
    device: str | torch.device = "cpu",
    batch_size: int = 256,
    force: bool = False,
) -> dict[str, Any]:
    """Embed the goal of ``run_dir``; returns what it wrote to ``reward.json``.

    ``data_root`` defaults to the dataset the run was trained on (its metadata);
    ``distance`` (distance-to-goal rewards only) defaults to ``l2``. A run whose encoder
    does not separate first from last frames is refused (RewardError) unless ``force``.
    """
    run = Path(run_dir)
    check_unlocked(run, "pretrain")
    root = _dataset(run, data_root)
    checkpoint = encoder_runs.model_checkpoint(run)
    if checkpoint is None:
        raise RewardError(f"{run} has no checkpoint yet: train it with `xirl pretrain`")
    info, _ = _embed(run, checkpoint, root, run, distance, device, batch_size, force)
    info["checkpoint"] = checkpoint.relative_to(run).as_posix()
    info["checkpoint_sha256"] = file_sha256(checkpoint)  # what load_reward checks
    atomic_write_json(run / REWARD_FILE, info)
    return info


def checkpoint_reward(
    run_dir: Path,
    checkpoint: Path,
    data_root: Path | None = None,
    device: str | torch.device = "cpu",
    batch_size: int = 256,
) -> RewardModel:
    """The reward ``embed_goal`` would make of ``checkpoint``, held in memory: the figures
    of a checkpoint before the run's model, or of a run still training, with nothing
    written to the run. An encoder that does not yet separate first from last frames
    gives no reward (RewardError), as embed_goal refuses it."""
    run = Path(run_dir)
    root = _dataset(run, data_root)
    with tempfile.TemporaryDirectory() as scratch:
        info, embedder = _embed(
            run, checkpoint, root, Path(scratch), None, device, batch_size, True
        )
        if info.get("forced"):
            raise RewardError(
                f"{checkpoint.name} of {run} does not separate first from last frames yet "
                f"(mean first-frame distance to the goal {info['mean_first_frame_distance']:.3g}):"
                " no reward to score"
            )
        kind = REWARD_KINDS[info["kind"]]
        return kind.load(Path(scratch), info, embedder, recorded_render_size(info))


def _embed(
    run: Path,
    checkpoint: Path,
    root: Path,
    out: Path,
    distance: str | None,
    device: str | torch.device,
    batch_size: int,
    force: bool = False,
) -> tuple[dict[str, Any], Embedder]:
    """reward.json's fields for ``checkpoint`` but the checkpoint's own, and its
    embedder; the kind's files (the goal) are written into ``out``."""
    metadata = rf.read_metadata(run, PRETRAINING_RUN)
    kind = REWARD_KINDS[ALGORITHMS[rf.read_config(run, PRETRAINING_RUN).algo].reward_kind]
    embodiments = metadata["embodiments"]
    records = list_videos(root, "train", embodiments)
    if not records:
        raise DatasetError(f"no training videos of {embodiments} in {root / 'train'}")
    embedder = encoder_runs.load_embedder(run, device, checkpoint)
    pairs = np.stack([_first_and_last(r, embedder.image_size) for r in records])
    own = kind.embed(out, embedder, pairs, distance, batch_size, force)
    info = {
        "version": REWARD_VERSION,
        "kind": kind.name,
        **own,
        "render_size": _render_size(root, records[0]),
        "image_size": embedder.image_size,
        "embedding_dim": embedder.embedding_dim,
        "num_videos": len(records),
        "embodiments": embodiments,
        "dataset": str(root.resolve()),
    }
    return info, embedder


def _dataset(run: Path, data_root: Path | None) -> Path:
    """``data_root``, else the dataset the run trained on (its metadata)."""
    if data_root is not None:
        return Path(data_root)
    return Path(rf.read_metadata(run, PRETRAINING_RUN)["dataset"])


def describe_reward(info: dict[str, Any]) -> str:
    """One line on a reward.json's reward (its kind's summary)."""
    return REWARD_KINDS[info.get("kind", "goal_distance")].summary(info)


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
