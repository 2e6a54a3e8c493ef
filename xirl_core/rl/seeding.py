"""Every random stream of an RL run, derived from the run's one seed.

Each consumer (training envs, evaluation envs, exploration and replay sampling, torch)
draws from its own ``SeedSequence([seed, stream, *ids])``, so changing how much one of
them draws never shifts another: adding evaluation episodes does not change training.
"""

from __future__ import annotations

import numpy as np

STREAMS: dict[str, int] = {"train_env": 1, "eval_env": 2, "learner": 3, "torch": 4}


def derive_seed(seed: int, stream: str, *ids: int) -> int:
    """A 32-bit seed for ``stream`` (a ``STREAMS`` name) and the integers ``ids``."""
    words = [int(seed), STREAMS[stream], *(int(i) for i in ids)]
    return int(np.random.SeedSequence(words).generate_state(1, dtype=np.uint32)[0])


def learner_rng(seed: int) -> np.random.Generator:
    """The generator of uniform seed actions and of replay sampling."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), STREAMS["learner"]]))
