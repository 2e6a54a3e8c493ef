"""Representation-learning losses, one module per algorithm (plain tensors in, a scalar out)."""

from xirl_core.losses.goal_classifier import goal_classifier_loss
from xirl_core.losses.lifs import invariance_loss, lifs_loss
from xirl_core.losses.simclr import nt_xent_loss
from xirl_core.losses.tcc import LOSS_TYPES, SIMILARITIES, tcc_loss
from xirl_core.losses.tcn import tcn_loss

__all__ = [
    "LOSS_TYPES",
    "SIMILARITIES",
    "goal_classifier_loss",
    "invariance_loss",
    "lifs_loss",
    "nt_xent_loss",
    "tcc_loss",
    "tcn_loss",
]
