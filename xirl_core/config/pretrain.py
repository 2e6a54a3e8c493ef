"""Settings of ``xirl pretrain``: learn an image encoder from demo videos (TCC first).

Sub-models group the settings by the part they feed: ``data`` (which videos, how
many per batch), ``model`` (the encoder), ``optim``, ``loss``, ``augment`` and
``train`` (iterations, seed, device, logging). The defaults are a CPU-sized first
version (a small CNN at 64 px); the reference's values are listed in the spec's
preset table and in docs/pretrain.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator

from xirl_core.config.augment import AugmentConfig
from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import EmbodimentList, EmbodimentName, ImageSize, Seed


def _registry_name(kind: str, registry: Callable[[], Mapping[str, Any]]) -> BeforeValidator:
    """A validator accepting the keys of a registry, imported only when validating (the
    registries live beside torch code, which the config module should not import)."""

    def check(value: Any) -> Any:
        names = registry()
        if value not in names:
            raise ValueError(f"unknown {kind} {value!r}; known: {', '.join(names)}")
        return value

    return BeforeValidator(check)


def _algorithms() -> Mapping[str, Any]:
    from xirl_core.algos import ALGORITHMS

    return ALGORITHMS


def _encoders() -> Mapping[str, Any]:
    from xirl_core.models.encoders import ENCODERS

    return ENCODERS


def _loss_types() -> Mapping[str, Any]:
    from xirl_core.losses.tcc import LOSS_TYPES

    return LOSS_TYPES


def _similarities() -> Mapping[str, Any]:
    from xirl_core.losses.tcc import SIMILARITIES

    return SIMILARITIES


class PretrainDataConfig(XirlConfig):
    """Which videos to train on and how a batch is drawn from them."""

    root: Path = Field(Path("data/xmagical"), description="Dataset folder (train/, valid/).")
    embodiments: EmbodimentList | None = Field(
        None, description="Embodiments to train on (default: all in the dataset but holdout)."
    )
    holdout: EmbodimentName | None = Field(
        None,
        description="Embodiment left out of training (the cross-embodiment setting); "
        "recorded in the run.",
    )
    image_size: ImageSize = Field(64, description="Side of the square encoder input, pixels.")
    frames_per_video: int = Field(
        32,
        ge=2,
        description="T, frames sampled per video (fewer when a video of the batch is "
        "shorter; spec: 40).",
    )
    videos_per_batch: int = Field(4, ge=2, description="B, videos per batch (spec: 4).")
    cache_dir: Path | None = Field(
        None,
        description="Folder keeping decoded, resized frames as .npy so reruns skip PNG "
        "decoding (default: decode into memory each run).",
    )
    load_workers: int = Field(2, ge=1, le=64, description="Threads decoding frames at start.")

    @model_validator(mode="after")
    def _holdout_not_trained(self) -> PretrainDataConfig:
        if self.holdout is not None and self.embodiments and self.holdout in self.embodiments:
            raise ValueError(
                f"holdout {self.holdout!r} is also in embodiments {self.embodiments}; "
                "a held-out embodiment cannot be trained on"
            )
        return self


class ModelConfig(XirlConfig):
    """The encoder phi."""

    encoder: Annotated[str, _registry_name("encoder", _encoders)] = Field(
        "small_cnn", description="Encoder architecture (xirl_core.models.ENCODERS)."
    )
    width: int = Field(32, ge=1, le=1024, description="Channels of the first conv block.")
    depth: int = Field(4, ge=1, le=8, description="Stride-2 conv blocks (small_cnn).")
    embedding_dim: int = Field(32, ge=1, le=4096, description="Embedding size D (spec: 32).")


class OptimConfig(XirlConfig):
    """Adam on the encoder."""

    lr: float = Field(1e-4, gt=0.0, description="Learning rate (spec: 1e-5 for ResNet-18).")
    weight_decay: float = Field(1e-4, ge=0.0, description="Adam's L2 weight decay (spec: 1e-4).")
    betas: tuple[float, float] = Field((0.9, 0.999), description="Adam betas (spec: 0.9, 0.999).")

    @field_validator("betas")
    @classmethod
    def _betas(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not all(0.0 <= b < 1.0 for b in value):
            raise ValueError(f"Adam betas must lie in [0, 1), got {value}")
        return value


class TCCLossConfig(XirlConfig):
    """The TCC loss (spec: deterministic, regression_mse, l2; temperature: see below)."""

    loss_type: Annotated[str, _registry_name("TCC loss type", _loss_types)] = Field(
        "regression_mse",
        description="regression_mse, regression_mse_var, regression_huber or classification.",
    )
    similarity: Annotated[str, _registry_name("TCC similarity", _similarities)] = Field(
        "l2", description="l2 (negative squared distance / D) or cosine (dot)."
    )
    # 0.1, not the reference's 1.0: measured on a 3 x 27-video 64 px dataset, the small
    # CNN at 1.0 stays at the trivial loss (~1/12) for 300 iterations whatever the lr
    # (1e-4, 1e-3); at 0.1 valid/loss falls from 0.083 to 0.009 (docs/pretrain.md).
    temperature: float = Field(
        0.1, gt=0.0, description="Softmax temperature (reference: 1.0, paper text: 0.1)."
    )
    normalize_embeddings: bool = Field(
        False, description="Unit-normalise embeddings inside the loss (spec: no)."
    )
    variance_lambda: float = Field(
        0.001, ge=0.0, description="Weight of log variance (regression_mse_var)."
    )
    huber_delta: float = Field(0.1, gt=0.0, description="Huber delta (regression_huber).")
    label_smoothing: float = Field(
        0.1, ge=0.0, lt=1.0, description="Label smoothing (classification)."
    )


class TrainConfig(XirlConfig):
    """How long, where, and how often to log, evaluate and checkpoint."""

    max_iters: int = Field(
        1000, ge=0, description="Training iterations in total (a resumed run continues to it)."
    )
    seed: Seed = Field(1, description="Seeds the encoder's init, the batches and the augments.")
    device: Literal["auto", "cpu", "cuda"] = Field(
        "auto", description="auto (cuda when available, else cpu), cpu or cuda."
    )
    num_threads: int | None = Field(
        None, ge=1, le=1024, description="torch CPU threads (default: all cores)."
    )
    log_every: int = Field(10, ge=1, description="Iterations between train/loss records.")
    eval_every: int = Field(100, ge=1, description="Iterations between valid/loss records.")
    eval_batches: int = Field(
        4, ge=0, le=1000, description="Fixed valid batches averaged into valid/loss (0: none)."
    )
    checkpoint_every: int = Field(
        100, ge=1, description="Iterations between checkpoints (and one at the end)."
    )


# Settings that do not change what the run computes: a run folder may be resumed with
# other values of these (the rest must be equal).
RESUMABLE_FIELDS: frozenset[str] = frozenset(
    {
        "train.max_iters",
        "train.device",
        "train.num_threads",
        "train.log_every",
        "train.eval_every",
        "train.checkpoint_every",
        "data.load_workers",
        "data.cache_dir",
    }
)


class PretrainConfig(XirlConfig):
    """One pretraining run: a run folder with its config, metrics and checkpoints."""

    algo: Annotated[str, _registry_name("algorithm", _algorithms)] = Field(
        "tcc", description="Representation algorithm (tcc, alias xirl)."
    )
    data: PretrainDataConfig = Field(default_factory=PretrainDataConfig, description="Data.")
    model: ModelConfig = Field(default_factory=ModelConfig, description="Encoder.")
    optim: OptimConfig = Field(default_factory=OptimConfig, description="Optimiser.")
    loss: TCCLossConfig = Field(default_factory=TCCLossConfig, description="TCC loss.")
    augment: AugmentConfig = Field(default_factory=AugmentConfig, description="Augmentation.")
    train: TrainConfig = Field(default_factory=TrainConfig, description="Training loop.")

    @field_validator("algo")
    @classmethod
    def _canonical_algo(cls, value: str) -> str:
        """Aliases (xirl) are stored as the algorithm's own name (tcc)."""
        return _algorithms()[value].name

    def fingerprint(self, resumable: frozenset[str] = RESUMABLE_FIELDS) -> dict[str, Any]:
        """Flattened settings that a resumed run must share (``RESUMABLE_FIELDS`` left out)."""
        return super().fingerprint(resumable)
