"""Which videos and which of their frames make up a training batch.

Two steps, each drawing from a numpy ``Generator`` the trainer seeds from the config
(and checkpoints, so a resumed run draws the same batches as an uninterrupted one):

- ``sample_videos``: B distinct videos uniformly at random from the whole pool, so
  one batch mixes the training embodiments (docs/design/method.md, "Sampling");
- a frame sampler of ``FRAME_SAMPLERS`` (the algorithm names which): indices
  ``(B, T)`` into those videos.

Short videos: the TCC loss needs the same T for every video of a batch, and the
"uniform" sampler takes T *distinct* frames. We keep both: a batch whose shortest video
has fewer than T frames uses T' = that video's frame count for all its videos, so the
short video contributes all its frames and every index stays distinct. Sampling with
replacement instead would put duplicate frames in a video, which gives the soft
nearest neighbour extra weight on them and two rows with one frame but different
classification labels. (The reference returned ``range(T)`` for a short video: indices
past its end.) ``FrameSampler.sample`` applies that rule for every sampler.

``short="pad"`` is the other choice, kept as a lever of the recipe: every video keeps
T frames, and a video shorter than T gives all its frames followed by its last frame
repeated (the reference's data loader pads this way). A batch with one short video then
no longer thins out the others, at the price of extra weight on the short video's last
frame (docs/design/method.md, "Sampling").

The samplers (``FRAME_SAMPLERS``; docs/design/baselines.md, "Samplers"), for a video of L frames:

- ``uniform`` (TCC, SimCLR): T' sorted distinct frames, uniformly at random;
- ``window`` (TCN): one contiguous window start .. start + T' - 1, start uniform;
- ``strided`` (LIFS): T' frames evenly spaced from the first to the last, no
  randomness: index k of every video is at the share k / (T' - 1) of its length, so
  the videos of a batch are aligned in time;
- ``goal`` (goal classifier): first a goal frame, uniform among the last 5, then T' - 1
  sorted distinct frames from before it.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

import numpy as np

from xirl_core.errors import XirlError
from xirl_core.registry import Registry


def sample_videos(num_videos: int, batch_size: int, rng: np.random.Generator) -> np.ndarray:
    """``batch_size`` distinct indices in ``range(num_videos)``, uniformly at random."""
    if batch_size < 1 or batch_size > num_videos:
        raise XirlError(
            f"a batch of {batch_size} distinct videos needs at least {batch_size} videos, "
            f"the pool has {num_videos}"
        )
    return rng.choice(num_videos, size=batch_size, replace=False)


SHORT_VIDEOS = Registry.of_names("short-video rule", ("cut", "pad"))


class FrameSampler(abc.ABC):
    """Public ``sample``: indices (B, T') of the frames to take from each of B videos;
    ``short`` says what a video shorter than T does to its batch (module docstring)."""

    def __init__(self, short: str = "cut") -> None:
        self.short = SHORT_VIDEOS.canonical(short)

    def sample(
        self, num_frames: Sequence[int], frames_per_video: int, rng: np.random.Generator
    ) -> np.ndarray:
        """int64 (len(num_frames), T'); T' = min(T, shortest video); distinct indices in
        each row, sorted except where the sampler says otherwise ("goal")."""
        if frames_per_video < 1:
            raise XirlError(f"frames per video must be >= 1, got {frames_per_video}")
        if min(num_frames) < 1:
            raise XirlError(f"every video needs a frame, got frame counts {list(num_frames)}")
        if self.short == "pad":
            rows = [self._padded(int(n), frames_per_video, rng) for n in num_frames]
            return np.stack(rows).astype(np.int64)
        t = min(frames_per_video, int(min(num_frames)))  # T': the shortest video's, if fewer
        return np.stack([self._sample(int(n), t, rng) for n in num_frames]).astype(np.int64)

    def _padded(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        """``t`` indices: the sampler's own when the video has ``t`` frames or more, else
        every frame and then the last one repeated."""
        if num_frames >= t:
            return self._sample(num_frames, t, rng)
        return np.minimum(np.arange(t), num_frames - 1)

    @abc.abstractmethod
    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        """``t`` indices into a video of ``num_frames`` frames (``t <= num_frames``)."""


class UniformFrameSampler(FrameSampler):
    """T sorted distinct frames drawn uniformly (TCC's sampler, docs/design/method.md)."""

    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        return np.sort(rng.choice(num_frames, size=t, replace=False))


class WindowFrameSampler(FrameSampler):
    """One contiguous window of T frames at a uniformly random start (TCN: positives and
    negatives are defined by their distance in frames, so the window keeps every frame)."""

    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        start = int(rng.integers(0, num_frames - t + 1))
        return np.arange(start, start + t)


class StridedFrameSampler(FrameSampler):
    """T frames evenly spaced from the first to the last (LIFS's time alignment); draws
    nothing from ``rng``. Distinct because the spacing (L - 1) / (T - 1) is at least 1."""

    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        if t == 1:
            return np.zeros(1, dtype=np.int64)
        return np.round(np.linspace(0, num_frames - 1, t)).astype(np.int64)


# The goal frame is one of a video's last GOAL_FRAMES frames (the reference's rule,
# docs/design/baselines.md; the paper's text says the last frame only).
GOAL_FRAMES = 5


class GoalFrameSampler(FrameSampler):
    """Index 0: a goal frame, uniform among the last ``GOAL_FRAMES`` frames; then T - 1
    sorted distinct frames from before it (the goal classifier's negatives).

    With a short video the goal is drawn from the frames that leave T - 1 before it, so
    a video of exactly T frames gives its last frame as the goal and all others."""

    def _sample(self, num_frames: int, t: int, rng: np.random.Generator) -> np.ndarray:
        lowest = max(num_frames - GOAL_FRAMES, t - 1)
        goal = int(rng.integers(lowest, num_frames))
        before = np.sort(rng.choice(goal, size=t - 1, replace=False))
        return np.concatenate([[goal], before])


FRAME_SAMPLERS: Registry[type[FrameSampler]] = Registry(
    "frame sampler",
    {
        "uniform": UniformFrameSampler,
        "window": WindowFrameSampler,
        "strided": StridedFrameSampler,
        "goal": GoalFrameSampler,
    },
)


def make_frame_sampler(name: str, short: str = "cut") -> FrameSampler:
    return FRAME_SAMPLERS.get(name)(short)
