"""Representation algorithms, by name: adding one is a file, its settings in
``xirl_core.config.algorithms`` (its loss settings in ``config.losses``) and a line here."""

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.algos.goal_classifier import GoalClassifier
from xirl_core.algos.imagenet import ImageNet
from xirl_core.algos.lifs import LIFS
from xirl_core.algos.simclr import SimCLR
from xirl_core.algos.tcc import TCC
from xirl_core.algos.tcn import TCN
from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.registry import Registry

# One class per name of ALGORITHM_SETTINGS (its aliases too: xirl is tcc).
ALGORITHMS: Registry[type[Algorithm]] = ALGORITHM_SETTINGS.implemented_by(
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
