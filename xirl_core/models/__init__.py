"""Encoders (a registry) and the eval-mode wrapper that embeds raw frames."""

from xirl_core.models.embedder import Embedder
from xirl_core.models.encoders import ENCODERS, SmallCNN

__all__ = ["ENCODERS", "Embedder", "SmallCNN"]
