"""The learned reward: frames -> -distance_scale * distance(phi(frame), goal).

``load_reward(run)`` is the one reward interface of train-rl, visualize and eval. It
reads what ``embed_goal`` wrote, checks that the checkpoint is still the one the goal
was embedded with, and returns a ``RewardModel``: a callable on uint8 RGB frames
(N, H, W, 3) of any size (they go through ``preprocess_frames``), one forward pass in
eval mode without gradients. ``render_size`` is the resolution the encoder's training
frames were rendered at: render env frames at that size before calling it, so they
look like the demos (spec: Names).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from xirl_core.errors import RewardError
from xirl_core.models.embedder import Embedder
from xirl_core.reward.distances import DISTANCES
from xirl_core.reward.goal import GOAL_FILE, REWARD_FILE, file_sha256
from xirl_core.train import run_folder as rf


class RewardModel:
    """Callable: uint8 RGB frames (N, H, W, 3) -> float32 rewards (N,), all <= 0."""

    def __init__(
        self,
        embedder: Embedder,
        goal: np.ndarray,
        distance_scale: float,
        distance: str = "l2",
        render_size: int | tuple[int, int] | None = None,
    ) -> None:
        if distance not in DISTANCES:
            raise RewardError(f"unknown distance {distance!r}; known: {', '.join(DISTANCES)}")
        if goal.shape != (embedder.embedding_dim,):
            raise RewardError(
                f"goal embedding has shape {goal.shape}, the encoder embeds to "
                f"({embedder.embedding_dim},)"
            )
        self.embedder = embedder
        self.goal = torch.as_tensor(goal, dtype=torch.float32, device=embedder.device)
        self.distance_scale = float(distance_scale)
        self.distance = distance
        self.render_size = render_size
        self.image_size = embedder.image_size

    @torch.no_grad()
    def __call__(self, frames: np.ndarray) -> np.ndarray:
        embs = self.embedder.embed(frames)
        dist = DISTANCES[self.distance](embs, self.goal)
        return (-self.distance_scale * dist).cpu().numpy().astype(np.float32)


def load_reward(run_dir: Path, device: str | torch.device = "cpu") -> RewardModel:
    """The reward of a pretraining run whose goal ``xirl embed-goal`` has embedded."""
    run = Path(run_dir)
    path = run / REWARD_FILE
    if not path.is_file():
        raise RewardError(
            f"{run} has no {REWARD_FILE}: embed its goal first with `xirl embed-goal {run}`"
        )
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        goal = np.load(run / info.get("goal_file", GOAL_FILE), allow_pickle=False)
        expected = info["checkpoint_sha256"]
        checkpoint = run / info["checkpoint"]
        scale, distance = float(info["distance_scale"]), str(info["distance"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RewardError(
            f"unreadable reward of {run} ({exc}); redo it with `xirl embed-goal {run}`"
        ) from exc
    actual = file_sha256(checkpoint) if checkpoint.is_file() else "(missing)"
    if actual != expected:
        raise RewardError(
            f"the checkpoint {checkpoint} is not the one {run}'s goal was embedded with "
            f"(sha256 {actual[:12]} != {expected[:12]}); redo it with `xirl embed-goal {run}`"
        )
    render = info.get("render_size")
    render_size = tuple(render) if isinstance(render, list) else render
    embedder = rf.load_embedder(run, device, checkpoint)
    return RewardModel(embedder, goal, scale, distance, render_size)
