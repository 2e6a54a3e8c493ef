"""Is a pretraining run learning? The two signs that it is not, and the verdict over a run.

A run can finish its iterations having learned nothing: every frame embedded to about
one point (docs/design/presets.md, "A run that learns nothing"). Its figures then say so in
one of two ways, each cheap to measure at an evaluation (``xirl_core.pretrain.validation``):

- ``valid/loss`` is still within ``TRIVIAL_TOLERANCE`` of ``valid/trivial_loss``, the
  loss of an embedding that tells no frame from another (``Algorithm.trivial_loss``;
  TCC's uniform matching, about 1/12). Any encoder that orders frames at all is below;
- ``valid/spread``, the spread of a valid video's embeddings around their mean as a
  share of their norm (``embedding_spread``), is below ``MIN_SPREAD``: the embedding
  does not move within a video, whatever the loss says.

``LearningCheck`` applies them after a warm-up (an untrained encoder is at the trivial
loss, and a run may sit there for a few hundred iterations before it takes off) and
remembers the verdict, for the one warning line, the run's metadata and its summary.
Early stopping never keeps an evaluation that fails them (``not_learning``), warm-up
or not: the lowest loss of a run that learns nothing is no model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

TRIVIAL_TOLERANCE = 0.05  # valid/loss at >= 95% of the trivial loss: not learning
# A video's embeddings spread around their mean by less than this share of their norm:
# collapsed (a trained encoder's spread is a sizable share; a collapsed one's is rounding).
MIN_SPREAD = 1e-3


def embedding_spread(videos: list[np.ndarray]) -> float:
    """Mean over videos (each (T, D)) of the RMS distance of its embeddings from their
    mean, over the RMS norm of all the embeddings: scale-free, ~0 when every frame of a
    video embeds to the same point. 0 when every embedding is 0. In float64: the
    squares of a large float32 embedding (random ImageNet-sized features) overflow."""
    videos = [np.asarray(v, dtype=np.float64) for v in videos]
    spreads = [float(np.sqrt(((v - v.mean(0)) ** 2).sum(-1).mean())) for v in videos]
    norm = float(np.sqrt(np.mean(np.concatenate([(v**2).sum(-1) for v in videos]))))
    return float(np.mean(spreads)) / norm if norm > 0.0 else 0.0


def not_learning(figures: dict[str, float]) -> str | None:
    """Why the evaluation ``figures`` say the encoder learned nothing, or None."""
    reasons = []
    loss, trivial = figures.get("valid/loss"), figures.get("valid/trivial_loss")
    if loss is not None and trivial is not None and loss >= (1 - TRIVIAL_TOLERANCE) * trivial:
        reasons.append(
            f"valid/loss {loss:.4g} is within {TRIVIAL_TOLERANCE:.0%} of {trivial:.4g}, the "
            "loss of an embedding that tells no frame from another"
        )
    spread = figures.get("valid/spread")
    if spread is not None and spread < MIN_SPREAD:
        reasons.append(
            f"a valid video's embeddings barely move (spread {spread:.2g} of their norm)"
        )
    return "; ".join(reasons) or None


def warning_line(iteration: int, reason: str) -> str:
    """The warning of a run found not learning at ``iteration`` (also its summary's)."""
    return (
        f"warning: the encoder is not learning at iteration {iteration}: {reason}; its "
        "reward would be noise (docs/guide/pretrain.md, 'When the encoder learns nothing')"
    )


class LearningCheck:
    """The verdict of the evaluations from ``after`` iterations on (None: never checked):
    the latest one, and the first that found the run not learning."""

    def __init__(self, after: int | None) -> None:
        self.after = after
        self.checked_at: int | None = None
        self.reason: str | None = None
        self.first_failed: int | None = None

    def update(self, reason: str | None, iteration: int) -> str | None:
        """Record one evaluation's ``not_learning`` reason; returns the warning line when
        the run turns not learning (once per turn, not at every evaluation after)."""
        if self.after is None or iteration < self.after:
            return None
        was_failing = self.checked_at is not None and self.reason is not None
        self.checked_at, self.reason = iteration, reason
        if reason is None or was_failing:
            return None
        if self.first_failed is None:
            self.first_failed = iteration
        return self.warning()

    def warning(self) -> str | None:
        """The one line saying the run is not learning (None while it is, or unchecked)."""
        if self.checked_at is None or self.reason is None:
            return None
        return warning_line(self.checked_at, self.reason)

    def metadata(self) -> dict[str, Any] | None:
        """The verdict for metadata.json (None before the warm-up ended)."""
        if self.checked_at is None:
            return None
        return {
            "iteration": self.checked_at,
            "learning": self.reason is None,
            "reason": self.reason,
            "first_not_learning": self.first_failed,
        }

    def state_dict(self) -> dict[str, Any]:
        return {
            "checked_at": self.checked_at,
            "reason": self.reason,
            "first_failed": self.first_failed,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.checked_at = state["checked_at"]
        self.reason = state["reason"]
        self.first_failed = state["first_failed"]
