"""Pretraining: the shared loop, its checks, its run folder, and the config-to-objects
factory."""

from xirl_core.pretrain.checkpoints import load_embedder
from xirl_core.pretrain.checks import training_embodiments
from xirl_core.pretrain.trainer import pretrain, write_untrained_run

__all__ = ["load_embedder", "pretrain", "training_embodiments", "write_untrained_run"]
