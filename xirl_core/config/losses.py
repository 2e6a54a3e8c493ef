"""Each algorithm's loss settings: the ``loss`` section of a pretraining config.

A ``LossConfig`` subclass per algorithm (``xirl_core.config.algorithms`` names which is
whose) is the one place its settings are validated and defaulted: the algorithm
(``xirl_core.algos``) and its loss function (``xirl_core.losses``) take the fields as
plain keyword arguments without defaults of their own. Names a setting chooses among
are registries of names here (``TCC_LOSS_TYPES``, ``TCC_SIMILARITIES``), which the loss
implements exactly (``implemented_by``), so this module needs no torch.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, model_validator

from xirl_core.config.base import XirlConfig
from xirl_core.registry import Registry

# TCC's loss types and similarities (xirl_core.losses.tcc implements them).
TCC_LOSS_TYPES = Registry.of_names(
    "TCC loss type", ("regression_mse", "regression_mse_var", "regression_huber", "classification")
)
TCC_SIMILARITIES = Registry.of_names(
    "TCC similarity",
    ("l2", "cosine"),
    descriptions={"l2": "negative squared distance / D", "cosine": "dot"},
)


class LossConfig(XirlConfig):
    """The base of every algorithm's loss settings (``AlgorithmSettings.loss_config``): a
    subclass per algorithm, its fields that algorithm's keyword arguments."""


class TCCLossConfig(LossConfig):
    """The TCC loss (reference: deterministic, regression_mse, l2; temperature: see below)."""

    loss_type: Annotated[str, BeforeValidator(TCC_LOSS_TYPES.canonical)] = Field(
        "regression_mse", description=f"{TCC_LOSS_TYPES.spoken()}."
    )
    similarity: Annotated[str, BeforeValidator(TCC_SIMILARITIES.canonical)] = Field(
        "l2", description=f"{TCC_SIMILARITIES.spoken()}."
    )
    # 0.1, not the reference's 1.0: measured on a 3 x 27-video 64 px dataset, the small
    # CNN at 1.0 stays at the trivial loss (~1/12) for 300 iterations whatever the lr
    # (1e-4, 1e-3); at 0.1 valid/loss falls from 0.083 to 0.009 (docs/design/presets.md).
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


class TCNLossConfig(LossConfig):
    """Positives within ``pos_radius`` frames, negatives beyond ``neg_radius`` (reference)."""

    pos_radius: int = Field(
        1, ge=1, description="Positives: frames at most this far (reference: 1)."
    )
    neg_radius: int = Field(
        4, ge=1, description="Negatives: frames more than this far away (reference: 4)."
    )
    num_negatives: int = Field(
        2, ge=1, le=64, description="Negatives drawn per anchor frame (reference: 2)."
    )
    # The reference's fixed value; the paper's text learns it (docs/design/baselines.md).
    temperature: float = Field(
        0.1, gt=0.0, description="d = squared L2 distance / temperature (reference: 0.1)."
    )
    margin: float = Field(
        1.0, gt=0.0, description="Negatives: max(0, margin - d)^2 (reference: 1)."
    )
    normalize_embeddings: bool = Field(
        True, description="Unit-normalise embeddings inside the loss (reference: yes)."
    )

    @model_validator(mode="after")
    def _negatives_beyond_positives(self) -> TCNLossConfig:
        if self.neg_radius < self.pos_radius:
            raise ValueError(
                f"neg_radius ({self.neg_radius}) must be at least pos_radius ({self.pos_radius})"
            )
        return self


class LIFSLossConfig(LossConfig):
    """Invariance temperature, reconstruction weight and size (the reference's values), decoder."""

    temperature: float = Field(
        0.1, gt=0.0, description="Invariance: squared L2 distance / temperature (reference: 0.1)."
    )
    reconstruction_weight: float = Field(
        1.0, ge=0.0, description="Weight of the reconstruction MSE (reference: 1)."
    )
    reconstruction_size: int = Field(
        28, ge=4, le=256, description="Side of the reconstructed frame, pixels (reference: 28)."
    )
    decoder_width: int = Field(
        32, ge=1, le=512, description="Channels of the decoder's last stage (at the frame size)."
    )
    # The default is what a config.yaml without the key (written before the U-Net) ran.
    decoder: Literal["unet", "pooled"] = Field(
        "pooled",
        description="unet: a U-Net on the encoder's stage maps (the reference's; both presets "
        "set it); pooled: from the pooled features alone (runs written before unet).",
    )


class GoalClassifierLossConfig(LossConfig):
    """BCE has no settings: goal frames (label 1) against the earlier frames (label 0)."""


class ImageNetLossConfig(LossConfig):
    """No loss: the ImageNet baseline does not train."""


class SimCLRLossConfig(LossConfig):
    """NT-Xent's temperature."""

    temperature: float = Field(
        0.1, gt=0.0, description="Softmax temperature of the cosine similarities."
    )
