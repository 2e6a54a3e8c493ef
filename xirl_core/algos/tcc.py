"""TCC (XIRL's representation): uniform frames, cycle-consistency loss."""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.tcc import tcc_loss


class TCC(Algorithm):
    """TCC as XIRL trains it (docs/design/method.md, "The TCC loss"; deterministic by default).

    The settings are ``TCCLossConfig``'s fields, passed on to ``tcc_loss``.
    ``generator`` feeds the cycle draws of stochastic matching (``None``: torch's
    global generator): state that advances with every batch, not a setting."""

    name = "tcc"
    frame_sampler = "uniform"

    def __init__(
        self,
        *,
        loss_type: str,
        similarity: str,
        temperature: float,
        normalize_embeddings: bool,
        variance_lambda: float,
        huber_delta: float,
        label_smoothing: float,
        stochastic_matching: bool,
        num_cycles: int | None,
        normalize_indices: bool,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(generator=generator)
        self.settings = {
            "loss_type": loss_type,
            "similarity": similarity,
            "temperature": temperature,
            "normalize_embeddings": normalize_embeddings,
            "variance_lambda": variance_lambda,
            "huber_delta": huber_delta,
            "label_smoothing": label_smoothing,
            "stochastic_matching": stochastic_matching,
            "num_cycles": num_cycles,
            "normalize_indices": normalize_indices,
        }

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        return tcc_loss(
            embs, batch.frame_idxs, batch.num_frames, **self.settings, generator=self.generator
        )
