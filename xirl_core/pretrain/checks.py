"""The checks a pretraining run passes before anything is written to its folder.

Nothing is written before every input has been read: the cheap checks (``preflight``:
device, holdout, videos, dataset.json, ImageNet weights, valid videos for early
stopping, the folder), then the checkpoint or initial weights and the frames
(``_Trainer.prepare``, decoding once), and only then the folder. A bad input of any
kind, a corrupt frame included, leaves a new run's folder unmade and a resumed run's
files as they were, so the corrected command runs in the same folder.

A folder another process holds is refused here already (no decoding first), and
again, with the folder checked anew (``check_folder``), when it is claimed.
"""

from __future__ import annotations

from pathlib import Path

import torch

from xirl_core import encoder_runs
from xirl_core.algos import ALGORITHMS
from xirl_core.config.base import absolute_paths, settings_diff
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.dataset import list_embodiments, list_splits, list_videos
from xirl_core.data.manifest import read_manifest
from xirl_core.devices import resolve_device
from xirl_core.encoder_runs import build_encoder
from xirl_core.errors import DatasetError, RunError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.folder_lock import check_unlocked, has_entries
from xirl_core.models.resnet import find_imagenet_checkpoint
from xirl_core.pretrain.factory import initialise_encoder, missing_imagenet_checkpoint
from xirl_core.run_folder import CONFIG_FILE, read_config


def training_embodiments(config: PretrainConfig) -> list[str]:
    """``data.embodiments``, or every embodiment of the train split but the holdout."""
    data = config.data
    if data.embodiments:
        return list(data.embodiments)
    present = list_embodiments(data.root, "train")
    chosen = [e for e in present if e != data.holdout]
    if not chosen:
        raise DatasetError(
            f"no embodiment to train on in {data.root / 'train'} "
            f"(has: {', '.join(present) or 'none'}; holdout: {data.holdout})"
        )
    return chosen


def preflight(config: PretrainConfig, run: Path) -> None:
    """The checks a bad input fails, before anything is written to the run folder: an
    input error leaves no folder behind (nor a changed config.yaml in a resumed one),
    so the corrected command can use the same folder. Only decoding the frames, too
    slow to do twice, comes after (``_Trainer.prepare``, still before the folder is
    written)."""
    resolve_device(config.train.device)
    check_holdout(config)
    embodiments = training_embodiments(config)
    root = config.data.root
    videos = list_videos(root, "train", embodiments)
    if not videos:
        raise DatasetError(f"no training videos of {embodiments} in {root}")
    batch = config.data.videos_per_batch
    if config.train.max_iters > 0 and len(videos) < batch:
        raise DatasetError(
            f"a batch holds data.videos_per_batch={batch} distinct videos, but "
            f"{root / 'train'} has {len(videos)} of {embodiments}; lower "
            f"data.videos_per_batch (at least 2) or train on more videos"
        )
    read_manifest(root)  # a broken dataset.json would fail at the metadata, later
    imagenet = (
        find_imagenet_checkpoint(config.model.weights) if config.model.init == "imagenet" else None
    )
    if imagenet is not None and encoder_runs.latest_checkpoint(run) is None:
        # Reads (and checks) the file the trainer will load (a resume loads none), so a bad
        # one fails here; under its own RNG state, so the caller's is untouched.
        with torch.random.fork_rng(devices=[]):
            initialise_encoder(build_encoder(config.model), config.model)
    algorithm = ALGORITHMS[config.algo]
    if not algorithm.trains and config.model.init == "imagenet" and imagenet is None:
        raise RunError(
            f"algorithm {config.algo} uses ImageNet weights as they are: "
            f"{missing_imagenet_checkpoint()} (nothing is downloaded)"
        )
    if config.train.early_stopping_patience is not None and config.train.max_iters > 0:
        valid = list_videos(root, "valid", embodiments) if "valid" in list_splits(root) else []
        if len(valid) < 2:
            raise DatasetError(
                f"early stopping needs valid/loss: at least 2 valid videos of {embodiments} "
                f"in {root / 'valid'} (found {len(valid)}); or set "
                "train.early_stopping_patience: null"
            )
    check_unlocked(run, "pretrain")
    check_folder(run, config)


def check_holdout(config: PretrainConfig) -> None:
    """A holdout the dataset does not have would silently train on every body. One with
    valid videos only is fine: a body with no training demos is the point of holding
    it out."""
    data = config.data
    if data.holdout is None:
        return
    root = Path(data.root)
    present = sorted({e for s in list_splits(root) for e in list_embodiments(root, s)})
    if data.holdout not in present:
        raise DatasetError(
            f"holdout {data.holdout!r} is in neither {root / 'train'} nor {root / 'valid'} "
            f"(the dataset has: {', '.join(present) or 'no embodiment'}); hold out one of those"
        )


def check_folder(run: Path, config: PretrainConfig) -> None:
    """Refuse a folder holding another run, or a run already past ``max_iters``."""
    path = run / CONFIG_FILE
    if path.is_file():
        old = read_config(run, PRETRAINING_RUN)  # which refuses an RL run's folder by name
        diff = settings_diff(absolute_paths(old).fingerprint(), config.fingerprint())
        if diff:
            raise RunError(
                f"{run} holds a run with other settings ({'; '.join(diff)}); "
                "use another folder, or the same settings to resume it"
            )
        latest = encoder_runs.latest_checkpoint(run)
        match = encoder_runs.CHECKPOINT_PATTERN.fullmatch(latest.name) if latest else None
        done = int(match.group(1)) if match else 0  # the name is the checkpoint's iteration
        if done > config.train.max_iters:
            raise RunError(
                f"{run} is at iteration {done}, past max_iters "
                f"{config.train.max_iters}; raise max_iters or use another folder"
            )
    elif has_entries(run):
        raise RunError(f"{run} is not empty and holds no {CONFIG_FILE}; use another folder")
