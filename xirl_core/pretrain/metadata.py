"""What a pretraining run's metadata.json says: what was trained on, how, and where the
run stands (``status``, ``iterations``). ``xirl_core.run_folder.write_metadata`` adds
when it started, when it was written and the software versions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.dataset import list_videos
from xirl_core.data.manifest import manifest_path, read_manifest
from xirl_core.encoder_runs import model_checkpoint
from xirl_core.io import file_sha256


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
) -> dict[str, Any]:
    """The facts of metadata.json of the run in ``run_dir``, trained with ``config``."""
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
        "model_checkpoint": _relative(model_checkpoint(run_dir), run_dir),
        "stopped_early": stopped_early,
        "learning_check": learning_check,
        "device": device,
        "num_threads": torch.get_num_threads(),
        "wall_clock_s": round(wall_clock_s, 3),
    }


def _relative(path: Path | None, root: Path) -> str | None:
    return None if path is None else path.relative_to(root).as_posix()


def _manifest_hash(root: Path) -> str | None:
    """sha256 of dataset.json: which exact dataset (settings and demos) was used."""
    path = manifest_path(root)
    return file_sha256(path) if path.is_file() else None
