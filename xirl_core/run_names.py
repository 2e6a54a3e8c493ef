"""The default names of run folders, shared by the commands and by sweeps.

``xirl pretrain`` and ``xirl train-rl`` name a run after what it is
(``tcc-holdout-gripper``, ``tcc-gripper-s0``); a sweep (``xirl_core.sweep``) uses the
same names with its cell ID appended, so a sweep's folders read like the ones a user
makes by hand.
"""

from __future__ import annotations

from collections.abc import Sequence


def pretrain_run_name(algo: str, holdout: str | None, embodiments: Sequence[str] | None) -> str:
    """``{algo}-holdout-{emb}`` (cross-embodiment), ``{algo}-same-{embs}`` or ``{algo}-all``."""
    if holdout is not None:
        tail = f"holdout-{holdout}"
    elif embodiments:
        tail = f"same-{'-'.join(embodiments)}"
    else:
        tail = "all"
    return f"{algo}-{tail}"


def rl_run_name(reward: str, embodiment: str, seed: int) -> str:
    """``{reward}-{embodiment}-s{seed}``, e.g. tcc-gripper-s0."""
    return f"{reward}-{embodiment}-s{seed}"
