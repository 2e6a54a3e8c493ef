"""TCC (XIRL's representation): uniform frames, cycle-consistency loss."""

from __future__ import annotations

from typing import Annotated

import torch
from pydantic import Field

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.config.pretrain import LossConfig, registry_name
from xirl_core.losses.tcc import LOSS_TYPES, SIMILARITIES, tcc_loss


class TCCLossConfig(LossConfig):
    """The TCC loss (reference: deterministic, regression_mse, l2; temperature: see below)."""

    loss_type: Annotated[str, registry_name(lambda: LOSS_TYPES)] = Field(
        "regression_mse", description=f"{LOSS_TYPES.spoken()}."
    )
    similarity: Annotated[str, registry_name(lambda: SIMILARITIES)] = Field(
        "l2", description=f"{SIMILARITIES.spoken()}."
    )
    # 0.1, not the reference's 1.0: measured on a 3 x 27-video 64 px dataset, the small
    # CNN at 1.0 stays at the trivial loss (~1/12) for 300 iterations whatever the lr
    # (1e-4, 1e-3); at 0.1 valid/loss falls from 0.083 to 0.009 (docs/pretrain.md).
    temperature: float = Field(
        0.1, gt=0.0, description="Softmax temperature (reference: 1.0, paper text: 0.1)."
    )
    normalize_embeddings: bool = Field(
        False, description="Unit-normalise embeddings inside the loss (reference: no)."
    )
    variance_lambda: float = Field(
        0.001, ge=0.0, description="Weight of log variance (regression_mse_var)."
    )
    huber_delta: float = Field(0.1, gt=0.0, description="Huber delta (regression_huber).")
    label_smoothing: float = Field(
        0.1, ge=0.0, lt=1.0, description="Label smoothing (classification)."
    )
    stochastic_matching: bool = Field(
        False,
        description="Random 2-video cycles from one start frame each (reference: no, every "
        "ordered pair and frame).",
    )
    num_cycles: int | None = Field(
        None, ge=1, description="Cycles per batch with stochastic matching (default B*T)."
    )
    normalize_indices: bool = Field(
        True, description="Regress time as frame index / video length (reference: yes)."
    )


class TCC(Algorithm):
    """TCC as XIRL trains it (docs/design/method.md, "The TCC loss"; deterministic by default).

    The settings are ``TCCLossConfig``'s fields, passed on to ``tcc_loss``.
    ``generator`` feeds the cycle draws of stochastic matching (``None``: torch's
    global generator): state that advances with every batch, not a setting."""

    name = "tcc"
    frame_sampler = "uniform"
    loss_config = TCCLossConfig
    presets = {
        # The reference's loss (the paper's text: temperature 0.1; docs/design/method.md).
        "paper": {
            "loss": {
                "loss_type": "regression_mse",
                "similarity": "l2",
                "temperature": 1.0,
                "normalize_embeddings": False,
            }
        },
    }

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
