"""Representation algorithms, by name: adding one is a file, its name in
``xirl_core.config.algorithms`` and a line here."""

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.algos.goal_classifier import GoalClassifier
from xirl_core.algos.imagenet import ImageNet
from xirl_core.algos.lifs import LIFS
from xirl_core.algos.simclr import SimCLR
from xirl_core.algos.tcc import TCC
from xirl_core.algos.tcn import TCN
from xirl_core.config.algorithms import ALGORITHM_NAMES
from xirl_core.registry import Registry

# One class per name of ALGORITHM_NAMES (its aliases too: xirl is tcc).
ALGORITHMS: Registry[type[Algorithm]] = ALGORITHM_NAMES.implemented_by(
    {
        "tcc": TCC,
        "tcn": TCN,
        "lifs": LIFS,
        "goal-classifier": GoalClassifier,
        "imagenet": ImageNet,
        "simclr": SimCLR,
    }
)

__all__ = [
    "ALGORITHMS",
    "LIFS",
    "TCC",
    "TCN",
    "Algorithm",
    "GoalClassifier",
    "ImageNet",
    "SimCLR",
    "VideoBatch",
]
