"""The replay buffer: numpy arrays of (obs, action, reward, next_obs, terminated).

Only ``terminated`` is stored as an episode end: a time-limit truncation is not the end
of the task, and its transition must still bootstrap (docs/design/rl.md,
"Bootstrapping"). Transitions are written in arrival order into a ring; sampling is
uniform with replacement.

For resuming, ``save`` writes the filled rows as one ``.npy`` per field plus
``buffer.json`` (no pickle); the caller makes the folder appear atomically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xirl_core.errors import XirlError
from xirl_core.io import load_npy

FIELDS: tuple[str, ...] = ("obs", "actions", "rewards", "next_obs", "terminated")
META_FILE = "buffer.json"


@dataclass
class Batch:
    """Sampled transitions, numpy, one row each; ``terminated`` is 0.0 or 1.0."""

    obs: np.ndarray  # [B, D] float32
    actions: np.ndarray  # [B, A] float32
    rewards: np.ndarray  # [B] float32
    next_obs: np.ndarray  # [B, D] float32
    terminated: np.ndarray  # [B] float32


class ReplayBuffer:
    """A fixed-capacity ring of transitions; the oldest are overwritten when full."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.obs_dim = int(obs_dim)
        self.action_dim = int(action_dim)
        # np.zeros maps untouched pages lazily, so a large capacity costs memory only
        # as it fills.
        self.arrays: dict[str, np.ndarray] = {
            "obs": np.zeros((capacity, obs_dim), np.float32),
            "actions": np.zeros((capacity, action_dim), np.float32),
            "rewards": np.zeros((capacity,), np.float32),
            "next_obs": np.zeros((capacity, obs_dim), np.float32),
            "terminated": np.zeros((capacity,), np.float32),
        }
        self.pos = 0  # next row to write
        self.size = 0
        self.added = 0  # transitions ever added (a counter, not bounded by capacity)

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> None:
        """Append N transitions (rows in order) to the ring."""
        values = {
            "obs": obs,
            "actions": actions,
            "rewards": rewards,
            "next_obs": next_obs,
            "terminated": terminated,
        }
        n = len(rewards)
        for name, value in values.items():
            value = np.asarray(value, dtype=np.float32)
            expected = (n, *self.arrays[name].shape[1:])
            if value.shape != expected:
                raise ValueError(f"{name} must have shape {expected}, got {value.shape}")
            values[name] = value
        rows = (self.pos + np.arange(n)) % self.capacity
        for name, value in values.items():
            self.arrays[name][rows] = value
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)
        self.added += n

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly, with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(**{name: self.arrays[name][idx] for name in FIELDS})

    def resized(self, capacity: int) -> ReplayBuffer:
        """A copy with another capacity holding the newest ``min(size, capacity)``
        transitions, oldest first (a resumed run that was given more steps)."""
        order = (
            np.arange(self.size)
            if self.size < self.capacity
            else ((self.pos + np.arange(self.capacity)) % self.capacity)
        )
        order = order[-capacity:]
        out = ReplayBuffer(capacity, self.obs_dim, self.action_dim)
        out.add(*(self.arrays[name][order] for name in FIELDS))
        out.added = self.added
        return out

    def save(self, folder: Path) -> None:
        """Write the filled rows and the ring position into ``folder`` (created)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=False)
        for name in FIELDS:
            np.save(folder / f"{name}.npy", self.arrays[name][: self.size], allow_pickle=False)
        meta = {
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "pos": self.pos,
            "size": self.size,
            "added": self.added,
        }
        (folder / META_FILE).write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")

    @classmethod
    def load(cls, folder: Path) -> ReplayBuffer:
        """The buffer ``save`` wrote into ``folder``."""
        folder = Path(folder)
        try:
            meta = json.loads((folder / META_FILE).read_text())
            buf = cls(meta["capacity"], meta["obs_dim"], meta["action_dim"])
            size = int(meta["size"])
            for name in FIELDS:
                data = load_npy(folder / f"{name}.npy")
                if data.shape != (size, *buf.arrays[name].shape[1:]):
                    raise ValueError(f"{name}.npy has shape {data.shape}")
                buf.arrays[name][:size] = data
        except (OSError, ValueError, KeyError) as exc:
            raise XirlError(f"cannot read replay buffer {folder}: {exc}") from exc
        buf.pos, buf.size, buf.added = int(meta["pos"]), size, int(meta["added"])
        return buf
