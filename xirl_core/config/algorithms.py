"""The names of the representation algorithms, for configs and help texts.

``xirl_core.algos.ALGORITHMS`` implements exactly these names (``implemented_by``); the
config validates ``algo`` against them without importing the algorithms (torch code).
"""

from __future__ import annotations

from xirl_core.registry import Registry

ALGORITHM_NAMES = Registry.of_names(
    "algorithm",
    ("tcc", "tcn", "lifs", "goal-classifier", "imagenet", "simclr"),
    aliases={"xirl": "tcc"},  # the paper's name for its TCC representation
)
