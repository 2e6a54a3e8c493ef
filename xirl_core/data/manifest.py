"""``dataset.json``: how a dataset was generated and what it holds, rebuilt from disk.

Later commands read the settings (image size, view, variant...) from here instead of
guessing them from the frames. The statistics are recomputed from the demos'
``demo.json`` files at every write, so the manifest always describes what is on disk,
also after an interrupted run.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from xirl_core import __version__
from xirl_core.config.fields import EMBODIMENTS, SPLITS
from xirl_core.data.store import DemoInfo, FailedDemo
from xirl_core.errors import DatasetError
from xirl_core.io import atomic_write_json

MANIFEST_NAME = "dataset.json"
MANIFEST_VERSION = 1
LENGTH_UNIT = "steps: a demo of T steps has T actions, T rewards and T + 1 frames and states"


def manifest_path(root: Path) -> Path:
    return Path(root) / MANIFEST_NAME


def read_manifest(root: Path) -> dict[str, Any] | None:
    """The manifest of ``root``, or None when it has none."""
    path = manifest_path(root)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"unreadable manifest {path}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("settings"), dict):
        raise DatasetError(f"manifest {path} has no 'settings' mapping")
    return data


def split_stats(demos: Iterable[DemoInfo], failed: Iterable[FailedDemo]) -> dict[str, Any]:
    """Counts and length statistics (population std) of one group of demos."""
    demos, failed = list(demos), list(failed)
    lengths = np.array([d.length for d in demos], dtype=np.float64)
    attempts = sum(d.attempts for d in demos) + sum(f.attempts for f in failed)
    has = lengths.size > 0
    return {
        "demos": len(demos),
        "solved": sum(d.solved for d in demos),
        "failed": len(failed),
        "attempts": attempts,
        "discarded": attempts - len(demos),
        "steps_mean": float(lengths.mean()) if has else None,
        "steps_std": float(lengths.std()) if has else None,
        "steps_min": int(lengths.min()) if has else None,
        "steps_max": int(lengths.max()) if has else None,
        "frames_mean": float(lengths.mean()) + 1.0 if has else None,
    }


def build_manifest(
    settings: dict[str, Any],
    demos: list[DemoInfo],
    failed: list[FailedDemo],
    embodiments: Iterable[str] = (),
) -> dict[str, Any]:
    """The manifest for these settings and this content; ``embodiments`` are listed even
    when they hold no demo yet."""
    names = set(embodiments) | {d.embodiment for d in demos} | {f.embodiment for f in failed}
    order = [e for e in EMBODIMENTS if e in names] + sorted(names - set(EMBODIMENTS))
    per_embodiment: dict[str, Any] = {}
    for emb in order:
        mine = [d for d in demos if d.embodiment == emb]
        mine_failed = [f for f in failed if f.embodiment == emb]
        entry = {
            split: split_stats(
                (d for d in mine if d.split == split), (f for f in mine_failed if f.split == split)
            )
            for split in SPLITS
        }
        entry["total"] = split_stats(mine, mine_failed)
        per_embodiment[emb] = entry
    return {
        "manifest_version": MANIFEST_VERSION,
        "created_by": "xirl collect",
        "xirl_version": __version__,
        "settings": dict(settings),
        "length_unit": LENGTH_UNIT,
        "splits": list(SPLITS),
        "embodiments": per_embodiment,
    }


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    atomic_write_json(manifest_path(root), manifest)
