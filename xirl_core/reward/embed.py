"""``embed_video``: embeddings of raw frames with a run's encoder, for evaluation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from xirl_core.encoder_runs import load_embedder
from xirl_core.models.embedder import Embedder
from xirl_core.reward.model import RewardModel


def embed_video(
    source: Path | str | Embedder | RewardModel,
    frames: np.ndarray,
    device: str | torch.device = "cpu",
    batch_size: int | None = 256,
) -> np.ndarray:
    """uint8 RGB frames (N, H, W, 3) -> float32 embeddings (N, D).

    ``source`` is a run folder (its encoder is loaded on ``device``), an ``Embedder``
    or a ``RewardModel`` already loaded (reuse one when embedding many videos). Same
    preprocessing and eval mode as the reward, so alignment metrics measure the
    reward's embedding.
    """
    if isinstance(source, RewardModel):
        embedder = source.embedder
    elif isinstance(source, Embedder):
        embedder = source
    else:
        embedder = load_embedder(Path(source), device)
    return embedder.embed(frames, batch_size).cpu().numpy().astype(np.float32)
