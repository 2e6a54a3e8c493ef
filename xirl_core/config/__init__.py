"""Typed configs, one per command, built from shared field types (``fields``)."""

from xirl_core.config.augment import AugmentConfig
from xirl_core.config.base import XirlConfig
from xirl_core.config.collect import CollectConfig
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.config.visualize import VisualizeDatasetConfig

__all__ = [
    "AugmentConfig",
    "CollectConfig",
    "PretrainConfig",
    "VisualizeDatasetConfig",
    "XirlConfig",
]
