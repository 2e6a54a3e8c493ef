"""What the configs need of each representation algorithm, by name.

``ALGORITHM_SETTINGS`` holds, per algorithm, its ``loss`` settings (a ``LossConfig``
subclass, ``xirl_core.config.losses``), its layer over each shared preset (frames per
video, iterations...), the model settings it needs (validated, and put in its presets)
and whether it trains at all. The configs validate ``algo`` and ``loss`` against it
without importing the algorithms (torch code): ``xirl_core.algos.ALGORITHMS``
implements exactly these names (``implemented_by``), and each algorithm class reads its
entry here (``Algorithm.loss_config``, ``presets``, ``required_model``, ``trains``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from xirl_core.config.losses import (
    GoalClassifierLossConfig,
    ImageNetLossConfig,
    LIFSLossConfig,
    LossConfig,
    SimCLRLossConfig,
    TCCLossConfig,
    TCNLossConfig,
)
from xirl_core.registry import Registry


@dataclass(frozen=True)
class AlgorithmSettings:
    """An algorithm as the configs see it."""

    loss_config: type[LossConfig]  # the pydantic model of its `loss` settings
    # preset name -> a settings layer over that shared preset (frames per video, iterations...)
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    # model setting -> the value this algorithm needs (in every preset, and validated)
    required_model: Mapping[str, Any] = field(default_factory=dict)
    # False: the encoder is used as initialised (no iterations), e.g. ImageNet features.
    trains: bool = True


# ImageNet's presets, all: the pretrained ResNet-18 without a head, zero iterations.
_NO_ITERATIONS = {"train": {"max_iters": 0}}


def _both_cpu(layer: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """An algorithm's layer over both cpu presets: its own values (frames per video, a
    decoder...) are the same whichever encoder the shared preset picks."""
    return {"cpu": layer, "cpu-small": layer}


ALGORITHM_SETTINGS: Registry[AlgorithmSettings] = Registry(
    "algorithm",
    {
        "tcc": AlgorithmSettings(
            TCCLossConfig,
            presets={
                # The reference's loss (the paper's text: temperature 0.1;
                # docs/design/method.md).
                "paper": {
                    "loss": {
                        "loss_type": "regression_mse",
                        "similarity": "l2",
                        "temperature": 1.0,
                        "normalize_embeddings": False,
                    }
                },
            },
        ),
        "tcn": AlgorithmSettings(
            TCNLossConfig,
            presets={
                "paper": {"data": {"frames_per_video": 40}, "train": {"max_iters": 4000}},
                **_both_cpu({"data": {"frames_per_video": 40}}),
            },
        ),
        # Early stopping: 4 evaluations without a new best valid/loss (cpu: 1000
        # iterations, paper: 2000), our choice; the reference gives no value
        # (docs/design/baselines.md).
        "lifs": AlgorithmSettings(
            LIFSLossConfig,
            presets={
                "paper": {
                    "data": {"frames_per_video": 15},
                    "loss": {"decoder": "unet"},
                    "train": {"max_iters": 8000, "early_stopping_patience": 4},
                },
                **_both_cpu(
                    {
                        "data": {"frames_per_video": 15},
                        "loss": {"decoder": "unet"},
                        "train": {"early_stopping_patience": 4},
                    }
                ),
            },
        ),
        "goal-classifier": AlgorithmSettings(
            GoalClassifierLossConfig,
            presets={
                "paper": {"data": {"frames_per_video": 15}, "train": {"max_iters": 6000}},
                **_both_cpu({"data": {"frames_per_video": 15}}),
            },
            required_model={"embedding_dim": 1},
        ),
        "imagenet": AlgorithmSettings(
            ImageNetLossConfig,
            presets={"paper": _NO_ITERATIONS, **_both_cpu(_NO_ITERATIONS)},
            required_model={"encoder": "resnet18", "init": "imagenet", "embedding_dim": None},
            trains=False,
        ),
        # Our choice (the reference gives no values; docs/design/baselines.md): many
        # frames per batch, few per video, since every other frame of the batch is a
        # negative; 4000 iterations as TCC.
        "simclr": AlgorithmSettings(
            SimCLRLossConfig,
            presets={
                "paper": {
                    "data": {"videos_per_batch": 16, "frames_per_video": 8},
                    "train": {"max_iters": 4000},
                },
                **_both_cpu({"data": {"videos_per_batch": 8, "frames_per_video": 8}}),
            },
        ),
    },
    aliases={"xirl": "tcc"},  # the paper's name for its TCC representation
)
