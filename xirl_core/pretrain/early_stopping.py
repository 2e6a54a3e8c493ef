"""Early stopping (``train.early_stopping_patience``): the lowest valid/loss so far.

After each evaluation, a new lowest ``valid/loss`` is written to
``checkpoints/best.pt`` (the run's model from then on); ``patience`` evaluations in a
row without one end the training there. The count is in the checkpoint
(``state_dict``), so a resumed run stops where an uninterrupted one does.
"""

from __future__ import annotations

import math
from typing import Any


class EarlyStopping:
    """The lowest valid/loss so far, where it was, and the evaluations since it."""

    def __init__(self, patience: int | None) -> None:
        self.patience = patience
        self.best_loss = math.inf
        self.best_iter = -1
        self.evals_since_best = 0

    @property
    def enabled(self) -> bool:
        return self.patience is not None

    @property
    def stopped(self) -> bool:
        return self.patience is not None and self.evals_since_best >= self.patience

    def update(self, loss: float | None, iteration: int) -> bool:
        """Count one evaluation; True when ``loss`` is a new best (strictly lower)."""
        if loss is None:
            return False
        if loss < self.best_loss:
            self.best_loss, self.best_iter, self.evals_since_best = loss, iteration, 0
            return True
        self.evals_since_best += 1
        return False

    def state_dict(self) -> dict[str, Any]:
        return {
            "best_loss": self.best_loss,
            "best_iter": self.best_iter,
            "evals_since_best": self.evals_since_best,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.best_loss = float(state["best_loss"])
        self.best_iter = int(state["best_iter"])
        self.evals_since_best = int(state["evals_since_best"])
