"""The iterations between two ``train/`` metrics records, and what their record says."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class LogWindow:
    """The iterations since the last metrics record: their losses, frames per video,
    seconds and the data loading's part of them. A checkpoint taken between two records
    (a stop's) keeps it, so the resumed run's next record averages the iterations an
    uninterrupted run's does, not just those after the resume."""

    losses: list[float] = field(default_factory=list)
    frames: list[int] = field(default_factory=list)
    seconds: float = 0.0
    data_s: float = 0.0

    def record(self) -> dict[str, float]:
        return {
            "train/loss": float(np.mean(self.losses)),
            "train/frames_per_video": float(np.mean(self.frames)),
            "train/s_per_iter": round(self.seconds / len(self.losses), 5),
            "train/data_share": round(self.data_s / self.seconds, 4) if self.seconds else 0.0,
        }

    def state_dict(self) -> dict[str, Any]:
        return {
            "losses": list(self.losses),
            "frames": list(self.frames),
            "seconds": self.seconds,
            "data_s": self.data_s,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> LogWindow:
        return cls(
            [float(x) for x in state["losses"]],
            [int(x) for x in state["frames"]],
            float(state["seconds"]),
            float(state["data_s"]),
        )
