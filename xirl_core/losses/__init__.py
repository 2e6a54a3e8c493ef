"""Representation-learning losses (TCC first; TCN and LIFS come with their algorithms)."""

from xirl_core.losses.tcc import LOSS_TYPES, SIMILARITIES, TCCOptions, tcc_loss

__all__ = ["LOSS_TYPES", "SIMILARITIES", "TCCOptions", "tcc_loss"]
