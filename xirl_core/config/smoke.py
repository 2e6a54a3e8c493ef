"""Small sizes for running the documentation's commands as a test: ``XIRL_DOCS_SMOKE=1``.

The README and the guide show commands at the sizes a user runs (1000 demos, 3000
encoder iterations); the docs test runs them verbatim, so the sizes shrink here
instead of in the commands. The variable is read in this module only; unset (or
``0``), every size is the one asked for.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

SMOKE_VARIABLE = "XIRL_DOCS_SMOKE"

# The largest value each size takes in a smoke run: the guide's own tiny commands fit
# under them unchanged (10 demos, 80 iterations, 16 frames a video, 1200 RL steps), the
# README's shrink (its pretraining is the cpu preset's ResNet-18 at 112 px).
SMOKE_CAPS: Mapping[str, int] = {
    "num_demos": 10,
    "max_iters": 80,
    "frames_per_video": 16,
    "steps": 1200,
    "seed_steps": 200,
    "eval_every": 400,
    "eval_episodes": 2,
    "rollouts": 4,
}


def smoke_run() -> bool:
    """Whether sizes are capped: ``XIRL_DOCS_SMOKE`` set to anything but "" or "0"."""
    return os.environ.get(SMOKE_VARIABLE, "") not in ("", "0")


def capped(name: str, value: int) -> int:
    """``value`` of the size ``name``, at most its smoke cap in a smoke run."""
    if smoke_run() and name in SMOKE_CAPS:
        return min(value, SMOKE_CAPS[name])
    return value
