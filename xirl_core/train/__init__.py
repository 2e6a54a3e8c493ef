"""Pretraining: the shared loop, its run folder, and the config-to-objects factory."""

from xirl_core.train.pretrain import pretrain, training_embodiments, write_untrained_run
from xirl_core.train.run_folder import load_embedder

__all__ = ["load_embedder", "pretrain", "training_embodiments", "write_untrained_run"]
