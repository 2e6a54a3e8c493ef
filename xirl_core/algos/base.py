"""What an algorithm is to the shared trainer: a frame sampler name and a loss.

``Algorithm.compute_loss`` (the fixed public method) embeds a batch's B*T frames in
one forward pass, with the encoder in training mode so BatchNorm normalises over all
of them (spec: Encoder), reshapes to (B, T, D) and hands that to the one hook a
subclass fills, ``_loss``. The trainer (``xirl_core.train.pretrain``) never knows
which algorithm it runs.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn


@dataclass(frozen=True)
class VideoBatch:
    """B videos' T sampled frames, ready for the encoder."""

    frames: torch.Tensor  # float32 (B, T, 3, H, W) in [0, 1], augmented for training
    frame_idxs: torch.Tensor  # int64 (B, T), indices into each video
    num_frames: torch.Tensor  # int64 (B,), each video's frame count

    def to(self, device: torch.device) -> VideoBatch:
        return VideoBatch(
            frames=self.frames.to(device, non_blocking=True),
            frame_idxs=self.frame_idxs.to(device),
            num_frames=self.num_frames.to(device),
        )


class Algorithm(abc.ABC):
    """A representation-learning algorithm: ``name``, ``frame_sampler``, ``_loss``."""

    name: ClassVar[str]
    frame_sampler: ClassVar[str]  # a key of xirl_core.data.samplers.FRAME_SAMPLERS
    # False: the encoder is used as initialised (no iterations), e.g. ImageNet features.
    trains: ClassVar[bool] = True
    # preset name -> a settings layer over that shared preset (frames per video, iterations...)
    presets: ClassVar[dict[str, dict[str, Any]]] = {}

    def compute_loss(self, encoder: nn.Module, batch: VideoBatch) -> dict[str, torch.Tensor]:
        """``{"loss": scalar}`` of ``batch``; the encoder's mode is left to the caller."""
        b, t = batch.frames.shape[:2]
        embs = encoder(batch.frames.flatten(0, 1)).view(b, t, -1)
        return {"loss": self._loss(embs, batch)}

    @abc.abstractmethod
    def _loss(self, embs: torch.Tensor, batch: VideoBatch) -> torch.Tensor:
        """The scalar loss of embeddings (B, T, D) of ``batch``."""
