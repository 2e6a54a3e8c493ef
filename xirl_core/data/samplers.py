"""Which videos and which of their frames make up a training batch.

Two steps, each drawing from a numpy ``Generator`` the trainer seeds from the config
(and checkpoints, so a resumed run draws the same batches as an uninterrupted one):

- ``sample_videos``: B distinct videos uniformly at random from the whole pool, so
  one batch mixes the training embodiments (spec: Sampling, "mixed in one batch");
- a frame sampler of ``FRAME_SAMPLERS`` (the algorithm names which): indices
  ``(B, T)`` into those videos.

Short videos: the TCC loss needs the same T for every video of a batch, and the spec's
"uniform" sampler takes T *distinct* frames. We keep both: a batch whose shortest video
has fewer than T frames uses T' = that video's frame count for all its videos, so the
short video contributes all its frames and every index stays distinct. Sampling with
replacement instead would put duplicate frames in a video, which gives the soft
nearest neighbour extra weight on them and two rows with one frame but different
classification labels. (The reference returned ``range(T)`` for a short video: indices
past its end.) Which rule applies is ``FrameSampler.batch_num_frames``, a method a
sampler may override.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

import numpy as np

from xirl_core.errors import XirlError


def sample_videos(num_videos: int, batch_size: int, rng: np.random.Generator) -> np.ndarray:
    """``batch_size`` distinct indices in ``range(num_videos)``, uniformly at random."""
    if batch_size < 1 or batch_size > num_videos:
        raise XirlError(
            f"a batch of {batch_size} distinct videos needs at least {batch_size} videos, "
            f"the pool has {num_videos}"
        )
    return rng.choice(num_videos, size=batch_size, replace=False)


class FrameSampler(abc.ABC):
    """Public ``sample``: indices (B, T') of the frames to take from each of B videos."""

    def sample(
        self, num_frames: Sequence[int], frames_per_video: int, rng: np.random.Generator
    ) -> np.ndarray:
        """int64 (len(num_frames), T'); T' = ``batch_num_frames(...)``, rows sorted."""
        if frames_per_video < 1:
            raise XirlError(f"frames per video must be >= 1, got {frames_per_video}")
        if min(num_frames) < 1:
            raise XirlError(f"every video needs a frame, got frame counts {list(num_frames)}")
        t = self.batch_num_frames(num_frames, frames_per_video)
        return np.stack([self._sample(int(n), t, rng) for n in num_frames]).astype(np.int64)

    def batch_num_frames(self, num_frames: Sequence[int], frames_per_video: int) -> int:
        """T' for the batch: T, or the shortest video's frame count when smaller."""
        return min(frames_per_video, int(min(num_frames)))

    @abc.abstractmethod
    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        """``t`` indices into a video of ``num_frames`` frames (``t <= num_frames``)."""


class UniformFrameSampler(FrameSampler):
    """T sorted distinct frames drawn uniformly (spec: TCC frame sampler "uniform")."""

    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        return np.sort(rng.choice(num_frames, size=t, replace=False))


FRAME_SAMPLERS: dict[str, type[FrameSampler]] = {
    "uniform": UniformFrameSampler,
}


def make_frame_sampler(name: str) -> FrameSampler:
    if name not in FRAME_SAMPLERS:
        raise XirlError(f"unknown frame sampler {name!r}; known: {', '.join(FRAME_SAMPLERS)}")
    return FRAME_SAMPLERS[name]()
