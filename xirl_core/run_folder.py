"""The files a run folder has whatever trained in it, pretraining or RL.

    {run}/config.yaml     the resolved config (PretrainConfig or RLConfig; reloads equal)
    {run}/metadata.json   the kind's own facts, plus when the run started, when the file
                          was last written, and the software versions
    {run}/metrics.jsonl   one JSON object per line, keyed by "iter" (pretraining) or
                          "step" (RL): ``STEP_KEYS``
    {run}/checkpoints/    each kind names its own files: ``iter_N.pt`` and ``best.pt``
                          (``xirl_core.encoder_runs``), ``latest.pt``, ``previous.pt``
                          and buffer folders (``xirl_core.rl.checkpoint``)

and each kind's own: a pretraining run's ``tensorboard/`` and, from ``embed-goal``,
``goal.npy`` and ``reward.json``; an RL run's ``videos/``.

A kind is ``xirl_core.folder_kinds.PRETRAINING_RUN`` or ``RL_RUN``; a reader given the
folder of the other kind refuses it by name. (``CONFIG_FILE`` is defined in
folder_kinds, which tells the kinds apart by it, and used from here.) Every problem
with these files is a ``RunError``. Every file is written atomically (metrics.jsonl is
appended to, one flushed line at a time: a torn last line is skipped by the reader).

metadata.json has one schema for both kinds; folders written before it (RL runs with
``created_at`` and flat ``xirl_version``, ``python``, ... keys) read as if written
with it (``read_metadata``), and take it when their run is resumed.
"""

from __future__ import annotations

import json
import math
import platform
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from xirl_core import __version__
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.config.rl import RLConfig
from xirl_core.errors import RunError
from xirl_core.folder_kinds import (
    CONFIG_FILE,
    NAMED,
    PRETRAINING_RUN,
    RL_RUN,
    refuse_other_kind,
)
from xirl_core.io import atomic_write_bytes, atomic_write_json, read_jsonl
from xirl_core.versioning import code_version

METADATA_FILE = "metadata.json"
METRICS_FILE = "metrics.jsonl"
CHECKPOINT_DIR = "checkpoints"
CONFIGS = {PRETRAINING_RUN: PretrainConfig, RL_RUN: RLConfig}
# The key of a metrics record's position in the run: iterations, env transitions.
STEP_KEYS = {PRETRAINING_RUN: "iter", RL_RUN: "step"}
# metadata.json of RL runs written before the one schema: flat version keys (and
# ``created_at`` for ``started_at``). Old key -> key in ``versions``.
LEGACY_VERSION_KEYS = {
    "xirl_version": "xirl",
    "python": "python",
    "platform": "platform",
    "torch": "torch",
    "numpy": "numpy",
    "gymnasium": "gymnasium",
}


# -- config.yaml ---------------------------------------------------------------------
def read_config(run_dir: Path, kind: str) -> PretrainConfig | RLConfig:
    """The config of the ``kind`` run in ``run_dir``."""
    refuse_other_kind(run_dir, kind, RunError)
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise RunError(f"not {NAMED[kind]} (no {CONFIG_FILE}): {run_dir}")
    return CONFIGS[kind].load_yaml(path)


# -- metadata.json -------------------------------------------------------------------
def read_metadata(run_dir: Path, kind: str) -> dict[str, Any]:
    """The metadata.json of the ``kind`` run in ``run_dir``, in the current schema."""
    refuse_other_kind(run_dir, kind, RunError)  # both kinds have one
    path = Path(run_dir) / METADATA_FILE
    try:
        metadata = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunError(f"not {NAMED[kind]} (no {METADATA_FILE}): {run_dir}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise RunError(f"unreadable {path}: {exc}") from exc
    if not isinstance(metadata, dict):
        raise RunError(f"unreadable {path}: not a JSON object")
    return _current_schema(metadata)


def write_metadata(run_dir: Path, facts: dict[str, Any]) -> None:
    """Write metadata.json: ``facts`` (the kind's own), ``started_at`` (kept from the
    file there, else now), ``updated_at`` (now) and ``versions``."""
    path = Path(run_dir) / METADATA_FILE
    now = _now()
    try:
        started = _current_schema(json.loads(path.read_text(encoding="utf-8")))["started_at"]
    except (OSError, ValueError, TypeError, KeyError):  # none yet, or unreadable
        started = now
    atomic_write_json(
        path, {**facts, "started_at": started, "updated_at": now, "versions": software_versions()}
    )


def software_versions() -> dict[str, str]:
    """The versions that made a run: xirl (and its git commit), Python, the platform, and
    the libraries whose numbers it depends on."""
    import torch  # loaded by every trainer by then; reading a run folder never needs it

    return {
        "xirl": __version__,
        "code": code_version(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "gymnasium": gymnasium.__version__,
    }


def _current_schema(metadata: dict[str, Any]) -> dict[str, Any]:
    """``metadata`` with an older RL run's keys under their current names."""
    out = dict(metadata)
    if "created_at" in out:
        out.setdefault("started_at", out.pop("created_at"))
    if "versions" not in out:
        flat = {new: out.pop(old) for old, new in LEGACY_VERSION_KEYS.items() if old in out}
        if flat:
            out["versions"] = flat
    return out


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# -- metrics.jsonl -------------------------------------------------------------------
def read_metrics(run_dir: Path) -> list[dict[str, Any]]:
    """The complete records of metrics.jsonl, in order (none if there is no file)."""
    return read_jsonl(Path(run_dir) / METRICS_FILE)


def append_metrics(run_dir: Path, record: dict[str, Any], null_nonfinite: bool = False) -> None:
    """Append ``record`` as one flushed line (keys sorted). ``null_nonfinite``: a nan or
    infinite value is written as null (strict JSON has no NaN; RL runs, whose losses
    and means may be undefined, write null for "not available")."""
    if null_nonfinite:
        record = {k: None if _nonfinite(v) else v for k, v in record.items()}
    with open(Path(run_dir) / METRICS_FILE, "a", encoding="utf-8") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
        f.flush()


def truncate_metrics(run_dir: Path, kind: str, last: int) -> None:
    """Keep the records up to position ``last`` (``STEP_KEYS[kind]``), atomically: those
    written after the checkpoint a run resumes from are redone."""
    key = STEP_KEYS[kind]
    kept = [r for r in read_metrics(run_dir) if r.get(key, 0) <= last]
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in kept)
    atomic_write_bytes(Path(run_dir) / METRICS_FILE, text.encode("utf-8"))


def _nonfinite(value: Any) -> bool:
    return isinstance(value, float) and not math.isfinite(value)
