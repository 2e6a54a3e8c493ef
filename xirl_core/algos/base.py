"""What an algorithm is to the shared trainer: a frame sampler, its settings and a loss.

``Algorithm.compute_loss`` (the fixed public method) embeds a batch's frames in one
forward pass, with the encoder in training mode so BatchNorm normalises over all of them
(as the reference, docs/design/method.md, "Encoder"), reshapes to (B, T, D) and hands
that to the one hook a subclass fills, ``_loss``. The trainer
(``xirl_core.pretrain.trainer``) never knows which algorithm it runs; what an algorithm
needs of it is declared here, as class attributes it reads:

| attribute | default | what the trainer does with it |
|---|---|---|
| ``frame_sampler`` | - | the ``FRAME_SAMPLERS`` name that picks each video's frames |
| ``loss_config`` | (config) | the pydantic model of the ``loss`` settings |
| ``presets`` | (config) | its layer over each shared preset (frames per video, iterations...) |
| ``required_model`` | (config) | model settings it needs (a 1-logit head, no head), validated |
| ``trains`` | (config) | False: no iterations, the encoder as initialised is the model |
| ``uses_features`` | False | ``_loss`` also gets the pooled backbone features (B, T, F) |
| ``feature_maps`` | False | with ``uses_features``: the encoder's stage maps instead |
| ``second_view`` | False | the batch carries a second, independent augmentation of its frames |
| ``augment_per_frame`` | False | augmentation draws per frame instead of per video |
| ``reward_kind`` | goal_distance | the ``xirl_core.reward`` kind ``embed-goal`` writes |

The four marked (config) are what the configs need too, so they are not written in the
class: they are read, by the class's ``name``, from its entry of
``xirl_core.config.algorithms.ALGORITHM_SETTINGS`` (which the config validates against
without importing torch code), whenever they are asked for.

``feature_maps`` may also be set per instance, by a setting (LIFS's ``loss.decoder``);
the stage maps are a list of (B * T, C_i, H_i, W_i), the encoder's first stage first
(``forward_with_feature_maps``). An algorithm may own trainable modules
(``self.modules``, filled by ``setup`` once the encoder exists): the trainer optimises
their parameters with the encoder's and keeps their state in the checkpoint.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.losses import LossConfig


@dataclass(frozen=True)
class VideoBatch:
    """B videos' T sampled frames, ready for the encoder."""

    frames: torch.Tensor  # float32 (B, T, 3, H, W) in [0, 1], augmented for training
    frame_idxs: torch.Tensor  # int64 (B, T), indices into each video
    num_frames: torch.Tensor  # int64 (B,), each video's frame count
    # float32 (B, T, 3, H, W): the same frames augmented again, independently (only for
    # an algorithm with ``second_view``; un-augmented in validation, like ``frames``).
    second_view: torch.Tensor | None = None

    def to(self, device: torch.device) -> VideoBatch:
        second = self.second_view
        return VideoBatch(
            frames=self.frames.to(device, non_blocking=True),
            frame_idxs=self.frame_idxs.to(device),
            num_frames=self.num_frames.to(device),
            second_view=None if second is None else second.to(device, non_blocking=True),
        )


class _FromSettings:
    """A class attribute that is the algorithm's ``AlgorithmSettings`` field of the same
    name, looked up by the class's ``name`` when read (from the class or an instance),
    so the settings may be registered before or after the class is defined."""

    def __set_name__(self, owner: type, attr: str) -> None:
        self.attr = attr

    def __get__(self, obj: object, cls: type[Algorithm]) -> Any:
        return getattr(ALGORITHM_SETTINGS.get(cls.name), self.attr)


class Algorithm(abc.ABC):
    """A representation-learning algorithm: ``name``, ``frame_sampler``, ``_loss``."""

    name: ClassVar[str]
    frame_sampler: ClassVar[str]  # a key of xirl_core.data.samplers.FRAME_SAMPLERS
    # ALGORITHM_SETTINGS[name]'s (AlgorithmSettings documents them).
    loss_config: ClassVar[type[LossConfig]] = _FromSettings()  # type: ignore[assignment]
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = _FromSettings()  # type: ignore[assignment]
    required_model: ClassVar[Mapping[str, Any]] = _FromSettings()  # type: ignore[assignment]
    trains: ClassVar[bool] = _FromSettings()  # type: ignore[assignment]
    uses_features: ClassVar[bool] = False
    feature_maps: bool = False  # not a ClassVar: an instance's setting may choose it
    second_view: ClassVar[bool] = False
    augment_per_frame: ClassVar[bool] = False
    reward_kind: ClassVar[str] = "goal_distance"  # a key of xirl_core.reward.REWARD_KINDS

    def __init__(self, *, generator: torch.Generator | None = None) -> None:
        """A subclass takes its ``loss_config`` fields as keyword-only arguments without
        defaults, then ``generator``: one way to build every algorithm, from settings
        validated once, with one set of defaults, the config's
        (``cls(**config.loss.model_dump(), generator=g)``, ``xirl_core.pretrain.factory``)."""
        # Draws of a stochastic loss (None: torch's global generator); the trainer
        # checkpoints it. State that advances with every batch, not a setting.
        self.generator = generator
        self.modules = nn.ModuleDict()

    def setup(self, encoder: nn.Module) -> None:  # noqa: B027 (a hook; default: nothing)
        """Build the algorithm's own modules for ``encoder`` (its ``feature_dim``,
        ``stage_channels``; called once, seeded, after it is built); default: none."""

    def compute_loss(self, encoder: nn.Module, batch: VideoBatch) -> dict[str, torch.Tensor]:
        """``{"loss": scalar}`` of ``batch``; the encoder's mode is left to the caller.

        With a second view the embeddings are (2B, T, D), rows B.. the second view's."""
        t = batch.frames.shape[1]
        frames = batch.frames
        if batch.second_view is not None:
            frames = torch.cat([frames, batch.second_view])
        flat = frames.flatten(0, 1)
        if not self.uses_features:
            embs = encoder(flat)
            return {"loss": self._loss(embs.view(-1, t, embs.shape[-1]), batch)}
        if self.feature_maps:
            embs, maps = encoder.forward_with_feature_maps(flat)
            return {"loss": self._loss(embs.view(-1, t, embs.shape[-1]), batch, maps)}
        embs, features = encoder.forward_with_features(flat)
        features = features.view(-1, t, features.shape[-1])
        return {"loss": self._loss(embs.view(-1, t, embs.shape[-1]), batch, features)}

    def trivial_loss(self, batch: VideoBatch, embedding_dim: int) -> torch.Tensor | None:
        """The loss of ``batch`` for an embedding that tells no frame from another (every
        frame at the origin): where a run that learns nothing stays (TCC: uniform
        matching), so validation can say when a run is still there
        (``xirl_core.pretrain.learning_check``). None for an algorithm whose loss also
        needs the encoder's features (LIFS's reconstruction): it has no such value."""
        if self.uses_features:
            return None
        views = 1 if batch.second_view is None else 2
        b, t = batch.frames.shape[:2]
        zeros = torch.zeros(views * b, t, embedding_dim, device=batch.frames.device)
        return self._loss(zeros, batch)

    @abc.abstractmethod
    def _loss(
        self,
        embs: torch.Tensor,
        batch: VideoBatch,
        features: torch.Tensor | Sequence[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        """The scalar loss of embeddings (B, T, D) of ``batch`` (and, for an algorithm
        with ``uses_features``, its pooled backbone features (B, T, F), or with
        ``feature_maps`` the encoder's stage maps)."""
