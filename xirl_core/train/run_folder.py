"""The files of a pretraining run folder, and the one way to load its encoder back.

    {run}/config.yaml          the resolved PretrainConfig (reloads equal)
    {run}/metadata.json        what was trained on, versions, device, wall clock, status
    {run}/metrics.jsonl        one JSON record per log / eval step ({"iter": n, ...})
    {run}/checkpoints/latest.pt  model, optimiser, iteration, RNG states (torch, no pickle
                               of objects: loaded with weights_only=True)
    {run}/goal.npy, reward.json  written by embed_goal (xirl_core.reward)

Every file is written atomically, so a run killed at any moment leaves a folder that
the next ``pretrain`` call resumes from its last checkpoint.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import torch

from xirl_core.config.pretrain import PretrainConfig
from xirl_core.errors import RunError
from xirl_core.io import atomic_write_bytes, atomic_write_json, read_jsonl
from xirl_core.models.embedder import Embedder
from xirl_core.train.factory import build_encoder

CONFIG_FILE = "config.yaml"
METADATA_FILE = "metadata.json"
METRICS_FILE = "metrics.jsonl"
CHECKPOINT_DIR = "checkpoints"
CHECKPOINT_FILE = f"{CHECKPOINT_DIR}/latest.pt"


def checkpoint_path(run_dir: Path) -> Path:
    return Path(run_dir) / CHECKPOINT_FILE


def load_config(run_dir: Path) -> PretrainConfig:
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise RunError(f"not a pretraining run (no {CONFIG_FILE}): {run_dir}")
    return PretrainConfig.load_yaml(path)


def load_metadata(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / METADATA_FILE
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunError(f"not a pretraining run (no {METADATA_FILE}): {run_dir}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise RunError(f"unreadable {path}: {exc}") from exc


def write_metadata(run_dir: Path, metadata: dict[str, Any]) -> None:
    atomic_write_json(Path(run_dir) / METADATA_FILE, metadata)


def save_checkpoint(run_dir: Path, state: dict[str, Any]) -> None:
    """``state`` holds tensors, numbers, strings, lists and dicts only."""
    buf = io.BytesIO()
    torch.save(state, buf)
    path = checkpoint_path(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(run_dir: Path, device: str | torch.device = "cpu") -> dict[str, Any]:
    path = checkpoint_path(run_dir)
    if not path.is_file():
        raise RunError(f"no checkpoint {CHECKPOINT_FILE} in {run_dir} (run `xirl pretrain`)")
    try:
        return torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch raises several types for corrupt files
        raise RunError(f"unreadable checkpoint {path}: {exc}") from exc


def read_metrics(run_dir: Path) -> list[dict[str, Any]]:
    """The complete records of metrics.jsonl (a torn last line is skipped)."""
    return read_jsonl(Path(run_dir) / METRICS_FILE)


def truncate_metrics(run_dir: Path, last_iter: int) -> None:
    """Keep the records up to ``last_iter`` (those after the checkpoint are redone)."""
    kept = [r for r in read_metrics(run_dir) if r.get("iter", 0) <= last_iter]
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in kept)
    atomic_write_bytes(Path(run_dir) / METRICS_FILE, text.encode("utf-8"))


def append_metrics(run_dir: Path, record: dict[str, Any]) -> None:
    with open(Path(run_dir) / METRICS_FILE, "a", encoding="utf-8") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
        f.flush()


def load_embedder(run_dir: Path, device: str | torch.device = "cpu") -> Embedder:
    """The run's encoder with its trained weights, in eval mode, at its input size."""
    config = load_config(run_dir)
    state = load_checkpoint(run_dir, device="cpu")
    encoder = build_encoder(config.model)
    try:
        encoder.load_state_dict(state["model"])
    except (KeyError, RuntimeError) as exc:
        raise RunError(f"checkpoint of {run_dir} does not fit its config.yaml: {exc}") from exc
    return Embedder(encoder, config.data.image_size, device)
