"""The RL run folder: its file names, creating it, checking a resume, and metadata.json.

<run>/config.yaml     the resolved RLConfig (the run can be redone from it)
      metadata.json   versions, device, dimensions, progress, finished flag
      metrics.jsonl   train/... every log_every, eval/... every eval_every steps
      checkpoints/    latest.pt + buffer-<step>-<token>/ (see checkpoint.py)
      .lock           while ``train_sac`` trains in it: one process at a time
                      (``xirl_core.folder_lock``)
"""

from __future__ import annotations

import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch

import xirl_core
from xirl_core.config.base import absolute_paths, settings_diff
from xirl_core.config.rl import RESUMABLE_FIELDS, RLConfig
from xirl_core.errors import XirlError
from xirl_core.folder_kinds import RL_RUN, refuse_other_kind
from xirl_core.folder_lock import has_entries
from xirl_core.io import atomic_write_json

CONFIG_FILE = "config.yaml"
METADATA_FILE = "metadata.json"
METRICS_FILE = "metrics.jsonl"
CHECKPOINT_DIR = "checkpoints"


def check_run_dir(out_dir: Path, config: RLConfig) -> bool:
    """Refuse a folder holding another run (settings other than ``RESUMABLE_FIELDS``) or
    foreign files; writes nothing. True if the folder holds this run already."""
    out_dir = Path(out_dir)
    cfg_path = out_dir / CONFIG_FILE
    if cfg_path.exists():
        refuse_other_kind(out_dir, RL_RUN)
        saved = absolute_paths(RLConfig.load_yaml(cfg_path))
        changed = settings_diff(saved.fingerprint(), absolute_paths(config).fingerprint())
        if changed:
            raise XirlError(
                f"{out_dir} holds a run with other settings ({', '.join(changed)}); only "
                f"{', '.join(sorted(RESUMABLE_FIELDS))} may change on resume"
            )
        return True
    if has_entries(out_dir):
        raise XirlError(f"{out_dir} is not empty and holds no {CONFIG_FILE}: not an RL run folder")
    return False


def prepare_run_dir(out_dir: Path, config: RLConfig) -> bool:
    """``check_run_dir``, then create the folder and write config.yaml (under the folder's
    lock: another process may have claimed the folder since an earlier check). True if
    the folder held the run already."""
    out_dir = Path(out_dir)
    held = check_run_dir(out_dir, config)
    out_dir.mkdir(parents=True, exist_ok=True)
    config.save_yaml(out_dir / CONFIG_FILE)
    return held


def write_metadata(out_dir: Path, facts: dict[str, Any]) -> None:
    """Update metadata.json with ``facts`` and the software versions (keeps created_at)."""
    path = Path(out_dir) / METADATA_FILE
    meta: dict[str, Any] = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    meta.setdefault("created_at", now)
    meta.update(
        updated_at=now,
        xirl_version=xirl_core.__version__,
        python=sys.version.split()[0],
        platform=platform.platform(),
        torch=torch.__version__,
        numpy=np.__version__,
        gymnasium=gymnasium.__version__,
        **facts,
    )
    atomic_write_json(path, meta)
