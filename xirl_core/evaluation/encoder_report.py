"""Is an encoder aware of task progress, within a body and across bodies? (eval-alignment)

Per embodiment of the dataset (the run's held-out one marked), on up to
``max_videos`` videos of one split, every frame embedded with the run's encoder
(eval mode, the shared preprocessing):

- ``within``: Kendall's tau (stride 3) and 2-/3-way cycle consistency among that
  embodiment's videos;
- ``cross``: the same with its videos as queries against every other embodiment's
  videos as references (how well time lines up across bodies, which is what a reward
  for an unseen body needs);
- ``reward`` (only for a run with a goal, ``xirl embed-goal``): Spearman's rho
  between the learned reward and the env's progress (fraction of debris in the goal,
  from the demos' saved rewards), averaged over the demos whose progress changes, and
  pooled over all frames of partial and failed rollouts of the noisy expert, which
  are the states an RL agent sees before it can solve the task.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

import xmagical
from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.config.smoke import capped
from xirl_core.data.dataset import VideoRecord, list_embodiments, list_videos
from xirl_core.data.manifest import read_manifest
from xirl_core.errors import DatasetError, RewardError
from xirl_core.evaluation.alignment import alignment_scores
from xirl_core.evaluation.reward_check import correlations, demo_frames, noisy_rollouts
from xirl_core.evaluation.scenes import check_scenes
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.io import atomic_write_json
from xirl_core.models.embedder import Embedder
from xirl_core.reward.goal import REWARD_FILE, checkpoint_reward
from xirl_core.reward.model import RewardModel, load_reward

ProgressCallback = Callable[[str], None]


def evaluate_encoder(
    run_dir: Path,
    data_root: Path | None = None,
    split: str = "valid",
    embodiments: list[str] | None = None,
    max_videos: int = 20,
    rollouts: int = 20,
    seed: int = 0,
    device: str | torch.device = "cpu",
    on_progress: ProgressCallback | None = None,
    scenes: bool = False,
    checkpoint: int | None = None,
) -> dict[str, Any]:
    """The figures above, as a JSON-ready dict (``nan`` becomes None). ``scenes``: also
    the hand-placed scene check and its finish margin per body (needs a goal and an
    X-MAGICAL dataset; xirl_core.evaluation.scenes). ``checkpoint``: score the kept
    checkpoint of that iteration instead of the run's model, its reward made in memory
    (``checkpoint_reward``): how the figures move over training, even while it trains."""
    rollouts = capped("rollouts", rollouts)
    run = Path(run_dir)
    metadata = rf.read_metadata(run, PRETRAINING_RUN)
    root = Path(data_root) if data_root is not None else Path(metadata["dataset"])
    present = list_embodiments(root, split)
    chosen = embodiments or present
    missing = [e for e in chosen if e not in present]
    if missing:
        raise DatasetError(
            f"embodiment {missing[0]!r} not found in {root / split} (has: {', '.join(present)})"
        )
    if checkpoint is not None:
        chosen_checkpoint = encoder_runs.checkpoint_at(run, checkpoint)
        reward = checkpoint_reward(run, chosen_checkpoint, root, device)
    else:
        chosen_checkpoint = None
        reward = load_reward(run, device) if (run / REWARD_FILE).is_file() else None
    is_xmagical = read_manifest(root) is not None
    if scenes and reward is None:
        raise RewardError(f"the scene check scores a reward: run `xirl embed-goal {run}` first")
    if scenes and not is_xmagical:
        raise DatasetError(
            f"the scene check places X-MAGICAL scenes; {root} is not an X-MAGICAL dataset"
        )
    embedder = reward.embedder if reward is not None else encoder_runs.load_embedder(run, device)
    say = on_progress or (lambda _text: None)
    records = {e: list_videos(root, split, [e])[:max_videos] for e in chosen}
    embs: dict[str, list[np.ndarray]] = {}
    for emb, recs in records.items():
        say(f"embedding {len(recs)} {emb} videos")
        embs[emb] = [_embed(embedder, r.load_frames()) for r in recs]
    out: dict[str, Any] = {}
    for emb in chosen:
        own = embs[emb]
        others = [x for e, vids in embs.items() if e != emb for x in vids]
        entry: dict[str, Any] = {
            "held_out": emb == metadata.get("holdout"),
            "trained_on": emb in metadata.get("embodiments", []),
            "videos": len(own),
            "within": _scores(own) if len(own) >= 2 else None,
            "cross": _scores(own, others) if own and others else None,
            "reward": None,
        }
        if reward is not None:
            say(f"scoring the reward on {emb}")
            entry["reward"] = _reward_figures(
                reward, records[emb], emb, rollouts, seed, is_xmagical
            )
        out[emb] = entry
    scene_report = None
    if scenes:
        say("scoring hand-placed scenes")
        scene_report = check_scenes(reward, [e for e in chosen if e in xmagical.EMBODIMENT_NAMES])
    return _jsonable(
        {
            "run": str(run),
            **({"checkpoint": chosen_checkpoint.name} if chosen_checkpoint else {}),
            "dataset": str(root),
            "split": split,
            "holdout": metadata.get("holdout"),
            "trained_on": metadata.get("embodiments"),
            "max_videos": max_videos,
            "has_reward": reward is not None,
            "embodiments": out,
            "scenes": scene_report,
        }
    )


def write_report(report: dict[str, Any], path: Path) -> None:
    atomic_write_json(Path(path), report)


def _embed(embedder: Embedder, frames: np.ndarray) -> np.ndarray:
    return embedder.embed(frames, batch_size=256).cpu().numpy().astype(np.float64)


def _scores(queries: list[np.ndarray], references: list[np.ndarray] | None = None) -> dict:
    s = alignment_scores(queries, references)
    return {"kendall_tau": s.kendall_tau, "cycle_2way": s.cycle_2way, "cycle_3way": s.cycle_3way}


def _reward_figures(
    reward: RewardModel,
    records: list[VideoRecord],
    embodiment: str,
    rollouts: int,
    seed: int,
    is_xmagical: bool,
) -> dict[str, Any]:
    demos = [demo_frames(r) for r in records if r.has_states and r.has_extra("rewards.npy")]
    figures: dict[str, Any] = {"demos_spearman": None, "rollouts_spearman": None}
    if demos:
        figures["demos_spearman"] = correlations(reward, demos)["per_video/progress"]
    if rollouts > 0 and is_xmagical:
        size = reward.render_size if isinstance(reward.render_size, int) else reward.image_size
        items = noisy_rollouts(embodiment, rollouts, size, seed=seed)
        scored = correlations(reward, items)
        figures["rollouts_spearman"] = scored["pooled/progress"]
        figures["rollout_frames"] = scored["frames"]
    return figures


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float | np.floating):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value
