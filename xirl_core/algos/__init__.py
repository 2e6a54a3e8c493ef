"""Representation algorithms, by name: adding one is a file and a line here."""

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.algos.goal_classifier import GoalClassifier
from xirl_core.algos.imagenet import ImageNet
from xirl_core.algos.lifs import LIFS
from xirl_core.algos.simclr import SimCLR
from xirl_core.algos.tcc import TCC
from xirl_core.algos.tcn import TCN
from xirl_core.registry import Registry

ALGORITHMS: Registry[type[Algorithm]] = Registry(
    "algorithm",
    {
        "tcc": TCC,
        "tcn": TCN,
        "lifs": LIFS,
        "goal-classifier": GoalClassifier,
        "imagenet": ImageNet,
        "simclr": SimCLR,
    },
    aliases={"xirl": "tcc"},  # the paper's name for its TCC representation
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
