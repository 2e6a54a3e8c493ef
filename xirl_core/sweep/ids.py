"""Stable cell IDs: the sha256 of what a cell computes, so that it is computed once.

A cell's ID hashes (as canonical JSON: sorted keys, no spaces) its stage, its resolved
settings as flattened dotted keys, and the IDs of the cells it depends on. Left out:

- the settings a run may change when it is resumed because they change how it runs, not
  what it computes (each config's ``RESUMABLE_FIELDS``: device, threads, logging and
  checkpoint cadence...), except ``train.max_iters`` and ``steps``, which do change the
  result (a longer pretraining is another encoder, hence another reward);
- paths into the sweep's folder (the dataset of a pretraining, the reward run of an RL
  run): the dependencies' IDs stand for them, so IDs do not depend on where the sweep
  lives.

Two cells with the same ID are the same cell: a pretraining that several RL seeds
use is one cell, and the IDs stay the same from run to run and whatever the order of
the grid's axes.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from typing import Any

from xirl_core.config.base import XirlConfig
from xirl_core.config.pretrain import RESUMABLE_FIELDS as PRETRAIN_RESUMABLE
from xirl_core.config.rl import RESUMABLE_FIELDS as RL_RESUMABLE

ID_FORMAT = 1  # bump when the hashed payload changes meaning (every ID changes with it)
SHORT = 8  # hex digits of an ID in folder names

# Resumable settings that still change what a run computes: kept in its ID.
KEPT_RESUMABLE = frozenset({"train.max_iters", "steps"})

# Settings of each stage left out of its ID (see the module docstring).
IGNORED: dict[str, frozenset[str]] = {
    "collect": frozenset({"out", "workers", "overwrite"}),
    "pretrain": frozenset(PRETRAIN_RESUMABLE - KEPT_RESUMABLE),
    "embed-goal": frozenset({"device"}),
    "eval-alignment": frozenset({"device"}),
    "train-rl": frozenset(RL_RESUMABLE - KEPT_RESUMABLE),
}
# Paths to the output of a dependency: left out when that dependency is a cell.
DEPENDENCY_PATHS: dict[str, frozenset[str]] = {
    "pretrain": frozenset({"data.root"}),
    "train-rl": frozenset({"reward_run"}),  # also resumable, listed for clarity
}


def identity(stage: str, config: XirlConfig, has_deps: bool) -> dict[str, Any]:
    """The flattened settings of ``config`` that its ID hashes."""
    ignored = IGNORED[stage] | (DEPENDENCY_PATHS.get(stage, frozenset()) if has_deps else set())
    return config.fingerprint(frozenset(ignored))


def cell_id(stage: str, settings: dict[str, Any], deps: Iterable[str]) -> str:
    """The sha256 (hex) of a cell's stage, hashed settings and dependency IDs."""
    payload = {"format": ID_FORMAT, "stage": stage, "settings": settings, "deps": sorted(deps)}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
