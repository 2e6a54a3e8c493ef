"""The reward's files in a pretraining run folder, and the checksum that ties them to
the checkpoint they were made from."""

from __future__ import annotations

import hashlib
from pathlib import Path

GOAL_FILE = "goal.npy"  # the goal embedding (distance-to-goal rewards only)
REWARD_FILE = "reward.json"  # the reward's kind and settings (every kind)
# 2: reward.json names its "kind"; version 1 files (no kind) are distance-to-goal.
REWARD_VERSION = 2


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
