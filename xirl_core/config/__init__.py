"""Typed configs, one per command, built from shared field types (``fields``)."""

from xirl_core.config.base import XirlConfig
from xirl_core.config.collect import CollectConfig
from xirl_core.config.visualize import VisualizeDatasetConfig

__all__ = ["CollectConfig", "VisualizeDatasetConfig", "XirlConfig"]
