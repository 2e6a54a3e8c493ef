"""The one function that turns raw uint8 RGB frames into encoder input.

Every path that feeds frames to an encoder goes through here: the frame cache of
pretraining (``resize_frames`` then ``frames_to_tensor``, the same two steps), the goal
embedding, evaluation and the reward model (``preprocess_frames``). The reference
implementation resized training frames with linear and reward frames with cubic
interpolation, and embedded the goal from augmented frames (a defect we correct:
docs/design/method.md, "One preprocessing path"); sharing this code is what keeps the
reward's frames looking like the encoder's training frames.

Choices, fixed here and nowhere else:

- one interpolation, ``cv2.INTER_AREA``, whatever the direction: it averages the
  source pixels a target pixel covers when downscaling (no aliasing of the thin
  X-MAGICAL outlines), and is a plain linear-like interpolation when upscaling;
- frames are resized to a square ``size x size`` (X-MAGICAL frames are square; a
  non-square frame is stretched, not cropped, so nothing of the arena is lost);
- values are scaled to [0, 1] floats, with no ImageNet mean/std normalisation
  (the reference's input, docs/design/method.md, "Encoder").
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from xirl_core.errors import FramesError

INTERPOLATION = cv2.INTER_AREA


def check_frames(frames: np.ndarray) -> np.ndarray:
    """``frames`` if it is a uint8 RGB batch (N, H, W, 3); else a FramesError."""
    if not isinstance(frames, np.ndarray):
        raise FramesError(f"expected frames as a numpy array, got {type(frames).__name__}")
    if frames.dtype != np.uint8 or frames.ndim != 4 or frames.shape[-1] != 3:
        hint = " (add a batch axis: frames[None])" if frames.ndim == 3 else ""
        raise FramesError(
            f"expected uint8 RGB frames of shape (N, H, W, 3), got {frames.dtype} "
            f"{tuple(frames.shape)}{hint}"
        )
    return frames


def resize_frames(frames: np.ndarray, size: int) -> np.ndarray:
    """uint8 (N, H, W, 3) -> uint8 (N, size, size, 3); frames already that size are copied."""
    frames = check_frames(frames)
    if size < 1:
        raise FramesError(f"image size must be positive, got {size}")
    n, h, w, _ = frames.shape
    if (h, w) == (size, size):
        return frames.copy()
    out = np.empty((n, size, size, 3), dtype=np.uint8)
    for i in range(n):
        out[i] = cv2.resize(frames[i], (size, size), interpolation=INTERPOLATION)
    return out


def frames_to_tensor(frames: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 (..., H, W, 3) -> float32 (..., 3, H, W) in [0, 1] (no other normalisation)."""
    tensor = torch.as_tensor(frames)
    if tensor.dtype != torch.uint8:
        raise FramesError(f"expected uint8 frames, got {tensor.dtype}")
    return tensor.movedim(-1, -3).to(torch.float32).div_(255.0)


def preprocess_frames(frames: np.ndarray, size: int) -> torch.Tensor:
    """uint8 RGB (N, H, W, 3), any H and W -> float32 (N, 3, size, size) in [0, 1]."""
    return frames_to_tensor(resize_frames(frames, size))
