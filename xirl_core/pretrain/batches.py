"""Training batches from a frame cache: videos, then frames, then the augmentation.

``BatchSource`` owns the two generators a batch is drawn from (numpy for the video and
frame choices, torch for the augmentation parameters) and exposes their state, which
the trainer checkpoints: a resumed run draws exactly the batches an uninterrupted run
would have drawn.

Two switches come from the algorithm (``Algorithm.second_view``,
``Algorithm.augment_per_frame``): a second view of the same frames augmented with
draws of its own (SimCLR's pairs), and augmentation drawn per frame instead of per
video. Off, the draws are exactly those of one per-video augmentation.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from xirl_core.algos.base import VideoBatch
from xirl_core.data.augment import VideoAugment
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import FrameSampler, sample_videos
from xirl_core.preprocess import frames_to_tensor


def gather_batch(
    cache: FrameCache, videos: np.ndarray, frame_idxs: np.ndarray, device: torch.device
) -> VideoBatch:
    """Un-augmented float frames (B, T, 3, H, W) of ``videos`` at ``frame_idxs``."""
    uint8 = np.stack([cache[int(v)].frames[idx] for v, idx in zip(videos, frame_idxs, strict=True)])
    return VideoBatch(
        frames=frames_to_tensor(torch.from_numpy(uint8).to(device)),
        frame_idxs=torch.from_numpy(frame_idxs).to(device),
        num_frames=torch.from_numpy(cache.num_frames[videos]).to(device),
    )


class BatchSource:
    """Endless random batches of ``videos_per_batch`` videos x ``frames_per_video``."""

    def __init__(
        self,
        cache: FrameCache,
        sampler: FrameSampler,
        videos_per_batch: int,
        frames_per_video: int,
        augment: VideoAugment,
        seed: int,
        second_view: bool = False,
        augment_per_frame: bool = False,
    ) -> None:
        self.cache = cache
        self.sampler = sampler
        self.videos_per_batch = videos_per_batch
        self.frames_per_video = frames_per_video
        self.augment = augment
        self.second_view = second_view
        self.augment_per_frame = augment_per_frame
        data_seq, aug_seq = np.random.SeedSequence(seed).spawn(2)
        self.rng = np.random.Generator(np.random.PCG64(data_seq))
        self.gen = torch.Generator().manual_seed(int(aug_seq.generate_state(1)[0]))

    def next(self, device: torch.device) -> VideoBatch:
        """One batch on ``device``; augmented there (parameters drawn on the CPU)."""
        videos = sample_videos(len(self.cache), self.videos_per_batch, self.rng)
        idxs = self.sampler.sample(self.cache.num_frames[videos], self.frames_per_video, self.rng)
        batch = gather_batch(self.cache, videos, idxs, device)
        return VideoBatch(
            frames=self._augmented(batch.frames),
            frame_idxs=batch.frame_idxs,
            num_frames=batch.num_frames,
            second_view=self._augmented(batch.frames) if self.second_view else None,
        )

    def _augmented(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, T, 3, H, W) augmented per video, or per frame (each frame a video of one)."""
        if not self.augment_per_frame:
            return self.augment.batch(frames, self.gen)
        return self.augment.batch(frames.flatten(0, 1).unsqueeze(1), self.gen).view_as(frames)

    def state_dict(self) -> dict[str, Any]:
        return {"numpy": self.rng.bit_generator.state, "torch": self.gen.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["numpy"]
        self.gen.set_state(state["torch"])


def fixed_batches(
    cache: FrameCache,
    sampler: FrameSampler,
    videos_per_batch: int,
    frames_per_video: int,
    count: int,
    seed: int,
    device: torch.device,
    second_view: bool = False,
) -> list[VideoBatch]:
    """``count`` un-augmented batches, the same at every call with the same seed
    (validation: comparable from one eval to the next and across resumes); with
    ``second_view`` the second view is the same un-augmented frames."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, 1])))
    b = min(videos_per_batch, len(cache))
    out = []
    for _ in range(count):
        videos = sample_videos(len(cache), b, rng)
        idxs = sampler.sample(cache.num_frames[videos], frames_per_video, rng)
        batch = gather_batch(cache, videos, idxs, device)
        if second_view:
            batch = dataclasses.replace(batch, second_view=batch.frames)
        out.append(batch)
    return out
