"""Seeds and splits of demos as pure functions of (base seed, embodiment, demo, attempt).

Nothing here depends on the order in which demos run or on the number of workers, so
a dataset is the same whether collected in one go, in parallel, or resumed; and
collecting more demos later only appends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from xirl_core.config.fields import EMBODIMENTS, canonical_name

# A word that is no embodiment index: it keeps the split's random stream apart from
# the attempts' streams, which all have an embodiment index (0-3) in that position.
SPLIT_STREAM = 1_000_003


def embodiment_index(embodiment: str) -> int:
    """Position in the fixed list gripper, shortstick, mediumstick, longstick."""
    return EMBODIMENTS.index(canonical_name("embodiment", embodiment, EMBODIMENTS))


@dataclass(frozen=True)
class AttemptSeeds:
    """What fixes one episode: the env's reset seed and the policy's generator seed."""

    env_seed: int
    policy_seed: np.random.SeedSequence

    def policy_rng(self) -> np.random.Generator:
        """A fresh generator each call, so a retried rollout replays exactly."""
        return np.random.default_rng(self.policy_seed)


def attempt_seeds(seed: int, embodiment: str, demo: int, attempt: int) -> AttemptSeeds:
    """Seeds of attempt ``attempt`` of demo ``demo``: SeedSequence([seed, emb, demo, attempt])."""
    root = np.random.SeedSequence([seed, embodiment_index(embodiment), demo, attempt])
    env_ss, policy_ss = root.spawn(2)
    env_seed = int(env_ss.generate_state(1, dtype=np.uint64)[0])
    return AttemptSeeds(env_seed=env_seed, policy_seed=policy_ss)


def split_phase(seed: int) -> float:
    """A seed-dependent offset in [0, 1) of the valid/train pattern (below)."""
    word = int(np.random.SeedSequence([seed, SPLIT_STREAM]).generate_state(1, np.uint64)[0])
    return (word >> 11) * 2.0**-53


def split_of(seed: int, demo: int, valid_fraction: float) -> str:
    """``"valid"`` or ``"train"`` for demo ``demo``, the same for every embodiment.

    Demo ``i`` is valid when ``floor((i + 1) f + p) > floor(i f + p)`` (f the valid
    fraction, p the seed's phase): among any first n demos, round(n f) +- 1 are valid,
    and the split of a demo never changes when more demos are collected. The demos of
    one embodiment are i.i.d. episodes, so the regular pattern biases nothing.
    """
    if not 0.0 <= valid_fraction < 1.0:
        raise ValueError(f"valid_fraction must be in [0, 1), got {valid_fraction!r}")
    p = split_phase(seed)
    valid = math.floor((demo + 1) * valid_fraction + p) > math.floor(demo * valid_fraction + p)
    return "valid" if valid else "train"
