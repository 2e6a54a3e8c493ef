"""Embed raw uint8 frames with a trained encoder: the goal, the reward and evaluation.

The one path from frames to embeddings outside training: ``preprocess_frames`` (no
augmentation), the encoder in eval mode (BatchNorm uses its running statistics, so a
frame's embedding does not depend on the other frames of the call), no gradients.

In fp32 and channels-last, as training runs it (``FastEncoder``): on a CPU that layout
makes the learned reward of ResNet-18 at 112 px about 1.6x faster at the batch of a
training step's envs (8 frames), its main cost in RL, and the small CNN's 1.3-1.5x
(docs/design/reward.md, "Speed"); the embeddings differ from the NCHW layout's by float
rounding only (~1e-8).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from xirl_core.models.precision import FastEncoder
from xirl_core.preprocess import check_frames, preprocess_frames


class Embedder:
    """An encoder with the input size it was trained at, on one device."""

    def __init__(self, encoder: nn.Module, image_size: int, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        self.encoder = encoder.to(self.device).eval()
        # What embed runs: the same weights, channels-last (see the module docstring).
        self.fast_encoder = FastEncoder(self.encoder, "fp32", channels_last=True)
        self.image_size = int(image_size)

    @property
    def embedding_dim(self) -> int:
        return int(self.encoder.embedding_dim)

    @torch.no_grad()
    def embed(self, frames: np.ndarray, batch_size: int | None = None) -> torch.Tensor:
        """uint8 RGB (N, H, W, 3), any H, W -> float32 (N, D) on ``self.device``.

        ``batch_size`` None embeds all N frames in one forward pass; otherwise in chunks
        of that many (the same values: eval-mode BatchNorm is per frame).
        """
        frames = check_frames(frames)
        self.encoder.eval()
        step = len(frames) if batch_size is None else max(1, batch_size)
        chunks = [
            self.fast_encoder(
                preprocess_frames(frames[i : i + step], self.image_size).to(self.device)
            )
            for i in range(0, len(frames), max(step, 1))
        ]
        if not chunks:
            return torch.zeros((0, self.embedding_dim), device=self.device)
        return chunks[0] if len(chunks) == 1 else torch.cat(chunks)
