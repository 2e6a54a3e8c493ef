"""Pretraining: the shared loop, its checks, its checkpoints, and the config-to-objects
factory. What the commands after it read of a run (its model checkpoint, its encoder:
``load_embedder``) is ``xirl_core.encoder_runs``, which imports none of this."""

from xirl_core.pretrain.checks import training_embodiments
from xirl_core.pretrain.trainer import pretrain, write_untrained_run

__all__ = ["pretrain", "training_embodiments", "write_untrained_run"]
