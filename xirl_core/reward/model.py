"""The learned rewards, one class per kind, and ``load_reward``, the one reward interface.

A ``RewardModel`` is a callable on uint8 RGB frames (N, H, W, 3) of any size (they go
through ``preprocess_frames``): one forward pass of the run's encoder in eval mode
without gradients, then the kind's map from embeddings to rewards. ``render_size`` is
the resolution the encoder's training frames were rendered at: render env frames at
that size before calling it, so they look like the demos (docs/design/method.md).

Reward kinds (``REWARD_KINDS``; an algorithm names its own, ``Algorithm.reward_kind``):

- ``goal_distance``: -distance_scale * distance(phi(frame), g), <= 0 (step 4 of the
  pipeline, docs/design/method.md); files goal.npy and reward.json;
- ``goal_probability``: sigmoid(logit(frame)) in [0, 1], the goal classifier's
  probability that the frame is a goal frame; file reward.json.

``load_reward(run)`` reads what ``embed_goal`` wrote, checks that the checkpoint is
still the one it was made from, and builds the kind's model. Each kind also makes its
files (``RewardKind.embed``), says in one line what it wrote (``summary``) and refuses
a reward it cannot be (``RewardKind.check``, run by ``check_reward`` before any work):
a distance to the goal of an encoder that maps every frame to one point (a collapsed
embedding, docs/design/presets.md) is rounding noise times a huge scale.
"""

from __future__ import annotations

import abc
import json
import math
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from xirl_core import encoder_runs
from xirl_core.errors import RewardError
from xirl_core.folder_kinds import PRETRAINING_RUN, refuse_other_kind
from xirl_core.io import atomic_write_bytes, file_sha256, load_npy, npy_bytes
from xirl_core.models.embedder import Embedder
from xirl_core.registry import Registry
from xirl_core.reward.distances import DISTANCES
from xirl_core.reward.files import GOAL_FILE, REWARD_FILE

RenderSize = int | tuple[int, int] | None

# The mean first-frame distance to the goal, as a share of the goal's norm, below which
# a distance-to-goal reward is refused: a trained encoder separates them by about its
# own scale, a collapsed one by float rounding (docs/design/reward.md has measured values).
MIN_SEPARATION = 1e-3


class RewardModel(abc.ABC):
    """Callable: uint8 RGB frames (N, H, W, 3) -> float32 rewards (N,)."""

    kind: ClassVar[str]

    def __init__(self, embedder: Embedder, render_size: RenderSize = None) -> None:
        self.embedder = embedder
        self.render_size = render_size
        self.image_size = embedder.image_size

    @torch.no_grad()
    def __call__(self, frames: np.ndarray) -> np.ndarray:
        return self._rewards(self.embedder.embed(frames)).cpu().numpy().astype(np.float32)

    @abc.abstractmethod
    def _rewards(self, embs: torch.Tensor) -> torch.Tensor:
        """Embeddings (N, D) -> rewards (N,)."""


class GoalDistanceReward(RewardModel):
    """-distance_scale * distance(phi(frame), goal): all <= 0, 0 at the goal embedding."""

    kind = "goal_distance"

    def __init__(
        self,
        embedder: Embedder,
        goal: np.ndarray,
        distance_scale: float,
        distance: str = "l2",
        render_size: RenderSize = None,
    ) -> None:
        self.distance_fn = DISTANCES.get(distance)  # a RewardError for an unknown one
        if goal.shape != (embedder.embedding_dim,):
            raise RewardError(
                f"goal embedding has shape {goal.shape}, the encoder embeds to "
                f"({embedder.embedding_dim},)"
            )
        super().__init__(embedder, render_size)
        self.goal = torch.as_tensor(goal, dtype=torch.float32, device=embedder.device)
        self.distance_scale = float(distance_scale)
        self.distance = distance

    def _rewards(self, embs: torch.Tensor) -> torch.Tensor:
        return -self.distance_scale * self.distance_fn(embs, self.goal)


class GoalProbabilityReward(RewardModel):
    """sigmoid(logit): the goal classifier's probability that a frame is a goal frame."""

    kind = "goal_probability"

    def __init__(self, embedder: Embedder, render_size: RenderSize = None) -> None:
        if embedder.embedding_dim != 1:
            raise RewardError(
                f"a goal-probability reward needs an encoder with one output (a logit), "
                f"this one has {embedder.embedding_dim}"
            )
        super().__init__(embedder, render_size)

    def _rewards(self, embs: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(embs[:, 0])


class RewardKind(abc.ABC):
    """How a kind of reward is made from a run (``embed``) and loaded back (``load``)."""

    name: ClassVar[str]

    @abc.abstractmethod
    def embed(
        self,
        run: Path,
        embedder: Embedder,
        first_and_last: np.ndarray,
        distance: str | None,
        batch_size: int,
        force: bool = False,
    ) -> dict[str, Any]:
        """Write the kind's files into ``run`` and return its reward.json fields, from the
        training videos' first and last frames (uint8 (V, 2, S, S, 3)); ``force`` writes
        a reward that ``check`` would refuse (recorded as ``forced``)."""

    def check(self, run: Path, info: dict[str, Any]) -> None:  # noqa: B027 (default: none)
        """Raise RewardError when ``info`` (reward.json) is no usable reward."""

    @abc.abstractmethod
    def load(
        self, run: Path, info: dict[str, Any], embedder: Embedder, render_size: RenderSize
    ) -> RewardModel:
        """The reward model of ``info`` (reward.json); KeyError/ValueError/OSError on a
        broken file (``load_reward`` reports them)."""

    @abc.abstractmethod
    def summary(self, info: dict[str, Any]) -> str:
        """One line on what ``embed`` found, for the command's output."""


class GoalDistance(RewardKind):
    """Step 3 of the pipeline (docs/design/method.md): g = mean phi(last frames);
    distance_scale = 1 / the mean L2 distance of phi(first frames) to g."""

    name = "goal_distance"

    def embed(
        self,
        run: Path,
        embedder: Embedder,
        first_and_last: np.ndarray,
        distance: str | None,
        batch_size: int,
        force: bool = False,
    ) -> dict[str, Any]:
        distance = "l2" if distance is None else distance
        DISTANCES.get(distance)  # refuses an unknown one (a RewardError)
        first = embedder.embed(first_and_last[:, 0], batch_size)
        goal = embedder.embed(first_and_last[:, 1], batch_size).mean(dim=0)
        mean_distance = float(DISTANCES["l2"](first, goal).mean())
        goal_np = goal.cpu().numpy().astype(np.float32)
        separation = first_frame_separation(mean_distance, goal_np)
        forced = separation < MIN_SEPARATION
        if forced and not force:
            raise RewardError(no_separation_message(run, mean_distance, separation))
        if not mean_distance > 0.0:
            raise RewardError(
                f"the first frames of {run}'s training videos embed onto their goal "
                "(mean distance 0): the encoder is degenerate, no reward scale exists"
            )
        atomic_write_bytes(run / GOAL_FILE, npy_bytes(goal_np))
        return {
            "distance": distance,
            "distance_scale": 1.0 / mean_distance,
            "mean_first_frame_distance": mean_distance,
            "first_frame_separation": separation,
            **({"forced": True} if forced else {}),
            "goal_file": GOAL_FILE,
        }

    def check(self, run: Path, info: dict[str, Any]) -> None:
        """Refuse a goal its first frames do not move away from, unless it was forced.
        A reward.json written before the separation was recorded gets it from goal.npy."""
        mean_distance = float(info["mean_first_frame_distance"])
        separation = info.get("first_frame_separation")
        if separation is None:
            goal = np.load(run / info.get("goal_file", GOAL_FILE), allow_pickle=False)
            separation = first_frame_separation(mean_distance, goal)
        if float(separation) < MIN_SEPARATION and not info.get("forced", False):
            raise RewardError(no_separation_message(run, mean_distance, float(separation)))

    def load(
        self, run: Path, info: dict[str, Any], embedder: Embedder, render_size: RenderSize
    ) -> RewardModel:
        goal = load_npy(run / info.get("goal_file", GOAL_FILE))
        scale, distance = float(info["distance_scale"]), str(info["distance"])
        return GoalDistanceReward(embedder, goal, scale, distance, render_size)

    def summary(self, info: dict[str, Any]) -> str:
        return (
            f"distance {info['distance']}, distance_scale {info['distance_scale']:.4g} "
            f"(mean first-frame distance {info['mean_first_frame_distance']:.4g})"
        )


class GoalProbability(RewardKind):
    """The classifier is its own reward: nothing to embed; the mean probabilities of the
    training videos' first and last frames are recorded as a check (low, high)."""

    name = "goal_probability"

    def embed(
        self,
        run: Path,
        embedder: Embedder,
        first_and_last: np.ndarray,
        distance: str | None,
        batch_size: int,
        force: bool = False,
    ) -> dict[str, Any]:
        if distance is not None:
            raise RewardError(
                f"--distance is for distance-to-goal rewards; {run} is a goal classifier, "
                "whose reward is its goal probability"
            )
        model = GoalProbabilityReward(embedder)
        first = model(first_and_last[:, 0])
        last = model(first_and_last[:, 1])
        return {
            "mean_first_frame_probability": float(first.mean()),
            "mean_last_frame_probability": float(last.mean()),
        }

    def load(
        self, run: Path, info: dict[str, Any], embedder: Embedder, render_size: RenderSize
    ) -> RewardModel:
        return GoalProbabilityReward(embedder, render_size)

    def summary(self, info: dict[str, Any]) -> str:
        return (
            f"goal probability, mean {info['mean_first_frame_probability']:.3f} on first "
            f"frames and {info['mean_last_frame_probability']:.3f} on last frames"
        )


def first_frame_separation(mean_first_frame_distance: float, goal: np.ndarray) -> float:
    """The mean first-frame distance to the goal as a share of the goal's norm: the
    scale-free sign that the encoder tells a video's start from its end (~0 when every
    frame embeds to the same point, whatever that point's norm)."""
    norm = float(np.linalg.norm(goal))
    if norm == 0.0:
        return math.inf if mean_first_frame_distance > 0.0 else 0.0
    return mean_first_frame_distance / norm


def no_separation_message(run: Path, mean_distance: float, separation: float) -> str:
    """The one line on a reward whose first frames sit on the goal: cause and fix."""
    return (
        f"{run}'s encoder does not separate first from last frames (mean first-frame "
        f"distance to the goal {mean_distance:.3g}, {separation:.2g} of the goal "
        "embedding's norm): it learned nothing (its embedding collapsed to a point), so "
        "its reward is noise; pretrain it again (docs/guide/pretrain.md, 'When the "
        f"encoder learns nothing'), or use it anyway with `xirl embed-goal --force {run}`"
    )


REWARD_KINDS: Registry[RewardKind] = Registry(
    "reward kind", {kind.name: kind for kind in (GoalDistance(), GoalProbability())}
)


def check_reward(run_dir: Path) -> tuple[RewardKind, dict[str, Any]]:
    """The kind and reward.json of a run's reward, refused (RewardError) when missing,
    unreadable, of an unknown kind, or no usable reward (``RewardKind.check``). Reads
    small files only, so a command calls it before any work."""
    run = Path(run_dir)
    refuse_other_kind(run, PRETRAINING_RUN, RewardError)  # else "embed its goal first"
    if not run.is_dir():  # else "has no reward.json", as if the run were there
        raise RewardError(f"no pretraining run at {run} (made by `xirl pretrain`)")
    path = run / REWARD_FILE
    if not path.is_file():
        raise RewardError(
            f"{run} has no {REWARD_FILE}: embed its goal first with `xirl embed-goal {run}`"
        )
    redo = f"redo it with `xirl embed-goal {run}`"
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        name = info.get("kind", GoalDistance.name)
        kind = REWARD_KINDS[name] if name in REWARD_KINDS else None
        if kind is not None:
            kind.check(run, info)
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise RewardError(f"unreadable reward of {run} ({exc}); {redo}") from exc
    if kind is None:
        raise RewardError(f"{path}: {REWARD_KINDS.unknown(info.get('kind'))}; {redo}")
    return kind, info


def recorded_render_size(info: dict[str, Any]) -> RenderSize:
    """reward.json's ``render_size`` as the reward takes it (JSON keeps [h, w] as a list)."""
    render = info.get("render_size")
    return tuple(render) if isinstance(render, list) else render


def load_reward(run_dir: Path, device: str | torch.device = "cpu") -> RewardModel:
    """The reward of a pretraining run whose goal ``xirl embed-goal`` has embedded."""
    run = Path(run_dir)
    kind, info = check_reward(run)
    redo = f"redo it with `xirl embed-goal {run}`"
    try:
        expected = info["checkpoint_sha256"]
        checkpoint = run / info["checkpoint"]
    except (KeyError, TypeError) as exc:
        raise RewardError(f"unreadable reward of {run} ({exc}); {redo}") from exc
    # Loaded before the digest is compared: a checkpoint that does not load is corrupt,
    # and that (not "another checkpoint than the goal's") is what to tell.
    embedder = encoder_runs.load_embedder(run, device, checkpoint) if checkpoint.is_file() else None
    actual = file_sha256(checkpoint) if embedder is not None else "(missing)"
    if embedder is None or actual != expected:
        raise RewardError(
            f"the checkpoint {checkpoint} is not the one {run}'s goal was embedded with "
            f"(sha256 {actual[:12]} != {expected[:12]}); {redo}"
        )
    try:
        return kind.load(run, info, embedder, recorded_render_size(info))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RewardError(f"unreadable reward of {run} ({exc}); {redo}") from exc
