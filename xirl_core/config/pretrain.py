"""Settings of ``xirl pretrain``: learn an image encoder from demo videos.

Sub-models group the settings by the part they feed: ``data`` (which videos, how
many per batch), ``model`` (the encoder), ``optim``, ``loss``, ``augment`` and
``train`` (iterations, seed, device, logging). The model's defaults are the
``cpu-small`` preset of TCC (a small CNN at 64 px, the first recipe measured on a 2-core
CPU); ``cpu`` (ResNet-18 at 112 px) and ``paper`` (the reference implementation's values)
are layers over them (``PRETRAIN_PRESETS``; docs/design/presets.md lists the paper's text
beside them), and each algorithm adds its own layer on top (``pretrain_preset``).

``loss`` holds the chosen algorithm's own settings: each algorithm has a ``LossConfig``
subclass (``xirl_core.config.losses``; ``AlgorithmSettings.loss_config`` in
``xirl_core.config.algorithms``), and ``loss`` is validated against the one of ``algo``,
so a new algorithm brings its settings without touching this module. Settings an
algorithm needs elsewhere (``AlgorithmSettings.required_model``, a non-training
algorithm's zero iterations) are checked here too, each error naming its key.

Like every module of ``xirl_core.config``, this one imports nothing of xirl's but the
config package and leaf modules (errors, the registry helper) and reads no file while
validating: it knows the algorithms and encoders by the names registries of the config
package, which their implementations are built from (``implemented_by``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    BeforeValidator,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.augment import AugmentConfig
from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import CategoryList, CategoryName, ImageSize, Seed
from xirl_core.config.layers import deep_merge
from xirl_core.config.losses import LossConfig
from xirl_core.registry import Registry, spoken_list

# Each preset is a layer over the model's defaults (which are the cpu-small preset's values):
# a nested dict of the settings it changes, so ``--config`` and ``--set`` go on top.
# The loss settings are the algorithm's own (``AlgorithmSettings.presets``).
PRETRAIN_PRESETS: Registry[dict[str, Any]] = Registry(
    "preset",
    {
        # The reference implementation's values; the paper's text differs on several
        # (docs/design/method.md, "The paper preset"; docs/design/presets.md lists both).
        "paper": {
            "data": {"image_size": 112, "frames_per_video": 40, "videos_per_batch": 4},
            "model": {"encoder": "resnet18", "embedding_dim": 32, "init": "imagenet"},
            "optim": {"lr": 1e-5, "weight_decay": 1e-4, "betas": [0.9, 0.999]},
            "augment": {"crop": {"scale": [0.8, 1.0]}},
            "train": {"max_iters": 4000, "seed": 1, "eval_every": 500, "checkpoint_every": 500},
        },
        # Chosen by measurement on a 2-core CPU (docs/design/presets.md, "Why the cpu preset
        # is what it is"): the reference's encoder from random init at 112 px, short
        # videos padded as the reference's loader does, the small CNN's training settings.
        "cpu": {
            "data": {"image_size": 112, "short_videos": "pad"},
            "model": {"encoder": "resnet18"},
        },
        # The first cpu recipe, the model's defaults: a small CNN at 64 px, 5-25 minutes
        # a pretraining here against ResNet-18's 50-90 (docs/design/presets.md).
        "cpu-small": {},
    },
    descriptions={
        "paper": "the reference's settings",
        "cpu": "ResNet-18 from random init at 112 px",
        "cpu-small": "the first cpu recipe: a small CNN at 64 px",
    },
)

# The encoders of ``xirl_core.models.encoders.ENCODERS`` (which implements exactly these).
ENCODER_NAMES = Registry.of_names("encoder", ("small_cnn", "resnet18"))


def _preset(value: Any) -> str:
    return PRETRAIN_PRESETS.canonical(value, fold_case=True)


PresetName = Annotated[str, BeforeValidator(_preset)]


def setting_error(loc: tuple[str, ...], value: Any, message: str) -> ValidationError:
    """A validation error of the setting at ``loc`` (raised from a model validator, so
    the CLI's one-line error names that key, not the whole config)."""
    error = PydanticCustomError("xirl_setting", "{message}", {"message": message})
    return ValidationError.from_exception_data(
        "PretrainConfig", [InitErrorDetails(type=error, loc=loc, input=value)]
    )


class PretrainDataConfig(XirlConfig):
    """Which videos to train on and how a batch is drawn from them."""

    root: Path = Field(Path("data/xmagical"), description="Dataset folder (train/, valid/).")
    # Category folders of the dataset: X-MAGICAL's bodies, or any of a user's own.
    embodiments: CategoryList | None = Field(
        None,
        description="Embodiments (category folders of train/) to train on (default: all in "
        "the dataset but holdout).",
    )
    holdout: CategoryName | None = Field(
        None,
        description="Embodiment (category folder) left out of training (the "
        "cross-embodiment setting); recorded in the run.",
    )
    image_size: ImageSize = Field(64, description="Side of the square encoder input, pixels.")
    frames_per_video: int = Field(
        32,
        ge=2,
        description="T, frames sampled per video (fewer when a video of the batch is "
        "shorter; reference: 40).",
    )
    videos_per_batch: int = Field(4, ge=2, description="B, videos per batch (reference: 4).")
    short_videos: Literal["cut", "pad"] = Field(
        "cut",
        description="A video shorter than T: cut (every video of its batch takes as many "
        "frames as it has) or pad (it gives all its frames, then its last one repeated; "
        "the reference's loader).",
    )
    cache: bool = Field(
        True,
        description="Keep decoded, resized frames on disk as .npy, so later runs skip "
        "decoding (rebuilt when a video changes).",
    )
    cache_dir: Path | None = Field(
        None, description="Where the frame cache lives (default: {root}/.cache)."
    )
    load_workers: int = Field(2, ge=1, le=64, description="Threads decoding frames at start.")

    @property
    def frame_cache_dir(self) -> Path | None:
        """The folder ``FrameCache`` keeps frames in; None: decode into memory only."""
        if not self.cache:
            return None
        return self.cache_dir if self.cache_dir is not None else Path(self.root) / ".cache"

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

    encoder: Annotated[str, BeforeValidator(ENCODER_NAMES.canonical)] = Field(
        "small_cnn", description=f"Encoder architecture: {ENCODER_NAMES.spoken()}."
    )
    width: int | None = Field(
        None,
        ge=1,
        le=1024,
        description="Channels of the first block (default: the encoder's own, 32 small_cnn, "
        "64 resnet18).",
    )
    # "auto", not a fixed 4: the small CNN's embedding spread at initialisation is set by
    # the size of the map it pools, and too small a spread keeps TCC at its trivial loss
    # (docs/design/presets.md, "A run that learns nothing").
    depth: int | Literal["auto"] | None = Field(
        "auto",
        description="Stride-2 blocks of small_cnn or stages of resnet18 (1-4); auto: for "
        "small_cnn the fewest blocks that pool a map of at most 4 x 4 px (4 at 33-64 px, 5 "
        "at 65-128), for resnet18 its own 4; null: the encoder's own (4).",
    )
    embedding_dim: int | None = Field(
        32,
        ge=1,
        le=4096,
        description="Embedding size D (reference: 32); null: no head, the backbone's pooled "
        "features are the embedding (512 for resnet18).",
    )
    init: Literal["random", "imagenet"] = Field(
        "random",
        description="Initial weights: random, or imagenet (resnet18 only: a torchvision "
        "checkpoint from `weights` or the torch hub cache; random, with a warning, when "
        "there is none, except for an algorithm that does not train).",
    )
    weights: Path | None = Field(
        None,
        description="A torchvision resnet18-*.pth file (default: looked up in the torch hub "
        "cache). Nothing is downloaded.",
    )

    @field_validator("depth", mode="before")
    @classmethod
    def _depth(cls, value: Any) -> Any:
        """One message for the three forms (the union's own errors name each branch)."""
        if value is None or value == "auto":
            return value
        if isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 8:
            return value
        raise ValueError("depth must be an integer from 1 to 8, auto or null")

    @model_validator(mode="after")
    def _imagenet_needs_resnet(self) -> ModelConfig:
        if self.init == "imagenet" and self.encoder != "resnet18":
            raise ValueError(
                f"init 'imagenet' needs encoder 'resnet18', got {self.encoder!r} "
                "(ImageNet weights exist only for the ResNet-18)"
            )
        return self


class OptimConfig(XirlConfig):
    """Adam on the encoder."""

    lr: float = Field(1e-4, gt=0.0, description="Learning rate (reference: 1e-5 for ResNet-18).")
    # 0, not the reference's 1e-4, for a small CNN from scratch: Adam's L2 term outweighs
    # the loss's gradient while the embeddings start close together, and then shrinks the
    # encoder to a point (docs/design/presets.md, "A run that learns nothing").
    weight_decay: float = Field(
        0.0, ge=0.0, description="Adam's weight decay (reference: 1e-4; cpu preset: 0)."
    )
    betas: tuple[float, float] = Field((0.9, 0.999), description="Betas (reference: 0.9, 0.999).")

    @field_validator("betas")
    @classmethod
    def _betas(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not all(0.0 <= b < 1.0 for b in value):
            raise ValueError(f"Adam betas must lie in [0, 1), got {value}")
        return value


class TrainConfig(XirlConfig):
    """How long, where, and how often to log, evaluate and checkpoint."""

    max_iters: int = Field(
        3000, ge=0, description="Training iterations in total (a resumed run continues to it)."
    )
    seed: Seed = Field(1, description="Seeds the encoder's init, the batches and the augments.")
    device: Literal["auto", "cpu", "cuda"] = Field(
        "auto", description="auto (cuda when available, else cpu), cpu or cuda."
    )
    num_threads: int | None = Field(
        None, ge=1, le=1024, description="torch CPU threads (default: all cores)."
    )
    log_every: int = Field(10, ge=1, description="Iterations between train/loss records.")
    eval_every: int = Field(250, ge=1, description="Iterations between valid/loss records.")
    eval_batches: int = Field(
        4, ge=0, le=1000, description="Fixed valid batches averaged into valid/loss (0: none)."
    )
    checkpoint_every: int = Field(
        250, ge=1, description="Iterations between checkpoints (and one at the end)."
    )
    keep_checkpoints: int = Field(
        3, ge=1, le=1000, description="Checkpoints kept (the newest; each names its iteration)."
    )
    eval_videos: int = Field(
        10,
        ge=0,
        le=1000,
        description="Valid videos per embodiment embedded for Kendall's tau at each "
        "evaluation (0: no tau).",
    )
    precision: Literal["auto", "fp32", "bf16"] = Field(
        "auto",
        description="Encoder arithmetic: bf16 autocast (the loss stays fp32), fp32, or auto "
        "(bf16 on a CPU with bf16 matrix units, fp32 otherwise).",
    )
    channels_last: bool = Field(
        True, description="Channels-last memory format for the encoder's convolutions."
    )
    tensorboard: bool = Field(
        True, description="Also write TensorBoard event files when tensorboard is installed."
    )
    early_stopping_patience: int | None = Field(
        None,
        ge=1,
        le=10_000,
        description="Stop after this many evaluations without a new lowest valid/loss and "
        "keep the best weights (checkpoints/best.pt, then the run's model); null: off.",
    )

    learning_check_after: int | None = Field(
        500,
        ge=0,
        description="From this iteration on, an evaluation whose valid/loss is still about "
        "the trivial loss, or whose embeddings do not move within a video, marks the run as "
        "not learning (a warning, metadata.json); null: never.",
    )

    @model_validator(mode="after")
    def _early_stopping_needs_valid_loss(self) -> TrainConfig:
        if self.early_stopping_patience is not None and self.eval_batches == 0:
            raise setting_error(
                ("eval_batches",),
                self.eval_batches,
                "early stopping (early_stopping_patience) needs valid/loss: eval_batches >= 1",
            )
        return self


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
        "train.keep_checkpoints",
        "train.eval_videos",
        "train.tensorboard",
        "train.learning_check_after",
        "preset",
        "data.load_workers",
        "data.cache",
        "data.cache_dir",
    }
)


# Settings added after run folders were first written, with their "off" value
# (``XirlConfig.added_off_values``).
ADDED_OFF_VALUES: dict[str, Any] = {
    "data.short_videos": "cut",
    "train.early_stopping_patience": None,
    "loss.decoder": "pooled",  # LIFS (its presets choose the reference's U-Net)
}


class PretrainConfig(XirlConfig):
    """One pretraining run: a run folder with its config, metrics and checkpoints."""

    added_off_values: ClassVar[Mapping[str, Any]] = ADDED_OFF_VALUES

    algo: Annotated[str, BeforeValidator(ALGORITHM_SETTINGS.canonical)] = Field(
        "tcc", description=f"Representation algorithm: {ALGORITHM_SETTINGS.spoken()}."
    )
    preset: PresetName | None = Field(
        None,
        description="The preset the defaults came from "
        f"({spoken_list(PRETRAIN_PRESETS.names())}), as recorded.",
    )
    data: PretrainDataConfig = Field(default_factory=PretrainDataConfig, description="Data.")
    model: ModelConfig = Field(default_factory=ModelConfig, description="Encoder.")
    optim: OptimConfig = Field(default_factory=OptimConfig, description="Optimiser.")
    loss: SerializeAsAny[LossConfig] = Field(
        default_factory=dict, description="The algorithm's loss settings (its loss_config)."
    )
    augment: AugmentConfig = Field(default_factory=AugmentConfig, description="Augmentation.")
    train: TrainConfig = Field(default_factory=TrainConfig, description="Training loop.")

    @field_validator("loss", mode="before")
    @classmethod
    def _loss_of_the_algorithm(cls, value: Any, info: ValidationInfo) -> Any:
        """Validate ``loss`` as the chosen algorithm's ``loss_config`` (errors keep their
        keys: loss.temperature). With an unknown ``algo`` only that error is reported."""
        algo = info.data.get("algo")
        if algo is None:
            return LossConfig()
        model = ALGORITHM_SETTINGS[algo].loss_config
        if isinstance(value, model):
            return value
        if isinstance(value, LossConfig):
            value = value.to_dict()
        return model.model_validate(value)

    @model_validator(mode="after")
    def _resolve_auto_depth(self) -> PretrainConfig:
        """``model.depth: auto`` becomes a number here, so config.yaml records the depth
        the encoder was built with (and reloads to the same model)."""
        if self.model.depth == "auto":
            size = self.data.image_size
            self.model.depth = small_cnn_depth(size) if self.model.encoder == "small_cnn" else None
        return self

    @model_validator(mode="after")
    def _what_the_algorithm_needs(self) -> PretrainConfig:
        algorithm = ALGORITHM_SETTINGS[self.algo]
        if not isinstance(self.loss, algorithm.loss_config):
            raise setting_error(
                ("loss",),
                self.loss.to_dict(),
                f"not the loss settings of algorithm {self.algo!r} "
                f"({algorithm.loss_config.__name__})",
            )
        for key, wanted in algorithm.required_model.items():
            got = getattr(self.model, key)
            if got != wanted:
                raise setting_error(
                    ("model", key),
                    got,
                    f"algorithm {self.algo} needs model.{key} {_shown(wanted)}",
                )
        if not algorithm.trains and self.train.max_iters != 0:
            raise setting_error(
                ("train", "max_iters"),
                self.train.max_iters,
                f"algorithm {self.algo} does not train: max_iters must be 0",
            )
        return self

    @classmethod
    def section_model(cls, name: str, data: Mapping[str, Any]) -> type[XirlConfig] | None:
        """The model of section ``name`` when it depends on other settings in ``data``
        (``loss``: the chosen algorithm's), for ``--set`` key checks
        (``xirl_core.config.layers.check_path``); None: the field's own type."""
        if name != "loss":
            return None
        return ALGORITHM_SETTINGS.get(data.get("algo", "tcc")).loss_config

    def fingerprint(self, resumable: frozenset[str] = RESUMABLE_FIELDS) -> dict[str, Any]:
        """Flattened settings that a resumed run must share (``RESUMABLE_FIELDS`` left
        out, and ``ADDED_OFF_VALUES`` where they are off)."""
        return super().fingerprint(resumable)


def small_cnn_depth(image_size: int, final_map: int = 4) -> int:
    """The fewest stride-2 blocks that bring ``image_size`` down to at most ``final_map``
    px. The small CNN averages its last map into the features, and the more positions
    of flat floor it averages the less its frames differ: at a fixed depth of 4, the
    initial within-video squared distance (per dimension) falls from 5.9e-3 at 64 px to
    2.7e-3 at 96 and 1.5e-3 at 128 (docs/design/presets.md)."""
    depth, side = 0, image_size
    while side > final_map:
        side, depth = -(-side // 2), depth + 1  # a 3x3, stride-2, padding-1 conv: ceil
    return max(depth, 1)


def default_preset() -> str:
    """``paper`` where torch sees a CUDA GPU (the reference's setting), else ``cpu``."""
    import torch  # the config package stays importable without loading torch

    return "paper" if torch.cuda.is_available() else "cpu"


def pretrain_preset(name: str, algo: str = "tcc") -> dict[str, Any]:
    """The layer of preset ``name`` for algorithm ``algo``: the shared preset, then the
    algorithm's own values for that preset (``AlgorithmSettings.presets``) and the model
    settings it needs (``AlgorithmSettings.required_model``), with ``algo`` and ``preset``
    recorded in it."""
    name = _preset(name)  # an UnknownNameError is an XirlError too
    algorithm = ALGORITHM_SETTINGS.get(algo)
    own = algorithm.presets.get(name, {})
    if algorithm.required_model:
        own = deep_merge(own, {"model": algorithm.required_model})
    return {**deep_merge(PRETRAIN_PRESETS[name], own), "algo": algo, "preset": name}


def _shown(value: Any) -> str:
    """A setting's value as a user types it in YAML (None -> null)."""
    return "null" if value is None else repr(value)
