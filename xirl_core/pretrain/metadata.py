"""What a pretraining run's metadata.json says: what was trained on, how, with which
software, and where the run stands (``status``, ``iterations``)."""

from __future__ import annotations

import platform
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core import __version__
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.dataset import list_videos
from xirl_core.data.manifest import manifest_path, read_manifest
from xirl_core.io import file_sha256
from xirl_core.pretrain import run_folder as rf
from xirl_core.versioning import code_version


def run_metadata(
    config: PretrainConfig,
    run_dir: Path,
    *,
    status: str,
    embodiments: list[str],
    init_weights: str,
    precision: str,
    iterations: int,
    stopped_early: bool,
    learning_check: dict[str, Any] | None,
    device: str,
    wall_clock_s: float,
    started_at: str,
) -> dict[str, Any]:
    """The metadata.json of the run in ``run_dir``, trained with ``config``."""
    manifest = read_manifest(config.data.root)
    records = list_videos(config.data.root, "train", embodiments)
    counts = {e: sum(r.embodiment == e for r in records) for e in embodiments}
    return {
        "algo": config.algo,
        "preset": config.preset,
        "status": status,
        "untrained": config.train.max_iters == 0,
        "embodiments": embodiments,
        "holdout": config.data.holdout,
        "dataset": str(Path(config.data.root).resolve()),
        "dataset_manifest_sha256": _manifest_hash(config.data.root),
        "dataset_image_size": (manifest or {}).get("settings", {}).get("image_size"),
        "train_videos": counts,
        "image_size": config.data.image_size,
        "encoder": config.model.encoder,
        "init_weights": init_weights,
        "precision": precision,
        "iterations": iterations,
        "model_checkpoint": _relative(rf.model_checkpoint(run_dir), run_dir),
        "stopped_early": stopped_early,
        "learning_check": learning_check,
        "device": device,
        "num_threads": torch.get_num_threads(),
        "wall_clock_s": round(wall_clock_s, 3),
        "started_at": started_at,
        "updated_at": now(),
        "versions": {
            "xirl": __version__,
            "code": code_version(),
            "torch": torch.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
    }


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _relative(path: Path | None, root: Path) -> str | None:
    return None if path is None else path.relative_to(root).as_posix()


def _manifest_hash(root: Path) -> str | None:
    """sha256 of dataset.json: which exact dataset (settings and demos) was used."""
    path = manifest_path(root)
    return file_sha256(path) if path.is_file() else None
