"""The names and format version of the reward's files in a pretraining run folder."""

from __future__ import annotations

GOAL_FILE = "goal.npy"  # the goal embedding (distance-to-goal rewards only)
REWARD_FILE = "reward.json"  # the reward's kind and settings (every kind)
# 2: reward.json names its "kind"; version 1 files (no kind) are distance-to-goal.
REWARD_VERSION = 2
