"""``train_sac``: SAC on one embodiment's SweepToTop with one reward kind, into a run folder.

    {run}/config.yaml, metadata.json, metrics.jsonl   ``xirl_core.run_folder``
    {run}/checkpoints/   latest.pt, previous.pt + buffer-<step>-<token>/ (``checkpoint.py``)
    {run}/videos/        step_{step:07d}_ep{j}.mp4 of evaluations (``evaluate.video_name``)
    {run}/.lock          while ``train_sac`` trains in it (``xirl_core.folder_lock``)

metrics.jsonl: one record per line, each with ``step``, the env transitions so far
(summed over the training envs), and ``wall_time``; ``train/...`` every ``log_every``
steps, ``eval/...`` every ``eval_every`` (``xirl report`` reads ``eval/success``, the
mean final eval_score). A value that is nan or infinite is written as null.

Steps count single-env transitions: each iteration steps all ``num_envs`` envs once,
stores their ``num_envs`` transitions, then makes ``num_envs * updates_per_step`` SAC
updates (after the first ``seed_steps`` transitions, taken with uniform random
actions). ``steps`` need not be a multiple of ``num_envs``: the last iteration keeps
the transitions of the first envs only, as many as are left, so a run stops at exactly
``steps`` (the others' episodes are cut off there, as every env's is at the end).

Calling ``train_sac`` again on the same folder resumes from the last checkpoint:
networks, optimisers, temperature, replay buffer, counters and RNG states come back;
metrics written after the checkpoint are dropped and replayed. The episodes in
progress at the checkpoint are not saved (their physics is not), so the resumed envs
start fresh episodes from seeds derived from the step count: a resumed run is a
faithful continuation, not a bit-identical replay. A SIGINT or SIGTERM stops the run
after the step it came in, with a checkpoint there (``xirl_core.stop_requests``), so an
interruption loses nothing. One process at a time trains in a
folder: ``train_sac`` holds its lock (``xirl_core.folder_lock``) from writing
config.yaml to the end, and a second one is refused before it writes anything. The
claim, the steps under stop requests and the caller's torch state are the frame it
shares with pretraining (``xirl_core.training_session``).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core.config.base import absolute_paths, settings_diff
from xirl_core.config.rl import RESUMABLE_FIELDS, RLConfig, SACConfig
from xirl_core.devices import resolve_device
from xirl_core.errors import RunError, XirlError
from xirl_core.folder_kinds import RL_RUN
from xirl_core.folder_lock import has_entries
from xirl_core.models.precision import resolve_precision
from xirl_core.rl.buffer import ReplayBuffer
from xirl_core.rl.checkpoint import PREVIOUS, load_checkpoint, save_checkpoint
from xirl_core.rl.collector import Collector, EpisodeEnd
from xirl_core.rl.envs import EnvBatch, make_rl_env
from xirl_core.rl.evaluate import evaluate, remove_stale_videos, video_name, write_eval_video
from xirl_core.rl.rewards import LEARNED_KINDS, FrameReward, RewardSource, make_reward_source
from xirl_core.rl.sac import SAC
from xirl_core.rl.seeding import derive_seed, learner_rng
from xirl_core.run_folder import (
    CHECKPOINT_DIR,
    CONFIG_FILE,
    append_metrics,
    read_config,
    truncate_metrics,
    write_metadata,
)
from xirl_core.training_session import caller_torch_state, claimed_folder, run_steps

# Evaluation episodes run side by side on at most this many envs (one forward pass
# per step); 64 holds the paper's 50 in one round.
MAX_EVAL_ENVS = 64
# Videos of the first ``eval_videos`` episodes of each evaluation:
# videos/step_{step:07d}_ep{j}.mp4 (evaluate.video_name).
VIDEOS_DIR = "videos"
CHECKPOINT_FORMAT = 1

LogCallback = Callable[[dict[str, Any]], None]


@dataclasses.dataclass
class Progress:
    """Counters of a run, saved in its checkpoint."""

    env_steps: int = 0
    episodes: int = 0
    wall_time: float = 0.0  # seconds of training, summed over sessions
    last_eval: int = -1  # env_steps of the last evaluation
    update_credit: float = 0.0  # fractional updates owed (updates_per_step < 1)


def make_agent(config: SACConfig, obs_dim: int, action_dim: int, device: torch.device) -> SAC:
    """The one place where a SACConfig becomes SAC's keyword arguments."""
    return SAC(
        obs_dim,
        action_dim,
        hidden_sizes=list(config.hidden_sizes),
        lr=config.lr,
        betas=tuple(config.adam_betas),
        init_temperature=config.init_temperature,
        learn_temperature=config.learn_temperature,
        target_entropy=config.target_entropy,
        log_std_min=config.log_std_min,
        log_std_max=config.log_std_max,
        discount=config.discount,
        tau=config.tau,
        critic_target_update_every=config.critic_target_update_every,
        actor_update_every=config.actor_update_every,
        device=device,
        precision=resolve_precision(config.precision, device),
    )


def make_reward(
    config: RLConfig, reward_model: FrameReward | None, device: str | torch.device = "cpu"
) -> RewardSource:
    """The run's reward source; loads ``config.reward_run`` (onto ``device``) when a
    learned kind has no model passed in."""
    if config.reward in LEARNED_KINDS and reward_model is None and config.reward_run is not None:
        try:  # imported here: the reward module is needed by the learned kinds only
            from xirl_core.reward import load_reward
        except ImportError as exc:
            raise XirlError(f"cannot load reward models: {exc}") from exc
        reward_model = load_reward(config.reward_run, device=device)
    return make_reward_source(config.reward, reward_model, config.env_reward_weight)


def _crossed(before: int, after: int, every: int) -> bool:
    """Whether a multiple of ``every`` lies in (before, after]."""
    return before // every != after // every


class _Interval:
    """Means of train metrics and finished episodes since the last train/ record."""

    def __init__(self) -> None:
        self.values: dict[str, list[torch.Tensor]] = defaultdict(list)
        self.episodes: list[EpisodeEnd] = []

    def add(self, metrics: dict[str, torch.Tensor]) -> None:
        for k, v in metrics.items():
            self.values[k].append(v)

    def record(self) -> dict[str, float]:
        out = {k: torch.stack(v).float().mean().item() for k, v in self.values.items()}
        if self.episodes:
            out["train/episode_return"] = float(np.mean([e.episode_return for e in self.episodes]))
            out["train/episode_score"] = float(np.mean([e.score for e in self.episodes]))
            out["train/episode_length"] = float(np.mean([e.length for e in self.episodes]))
        self.values.clear()
        self.episodes.clear()
        return out


class _Run:
    """One session of an RL run: the envs, the agent, the buffer and the counters."""

    def __init__(
        self,
        config: RLConfig,
        out_dir: Path,
        reward: RewardSource,
        on_log: LogCallback | None,
        on_note: Callable[[str], None] | None = None,
    ) -> None:
        self.config, self.out_dir, self.on_log = config, out_dir, on_log
        self.on_note = on_note or (lambda _text: None)
        self.device = resolve_device(config.device)
        self.reward = reward
        self.train_envs = EnvBatch([self._env(reward) for _ in range(config.num_envs)])
        n_eval = min(config.eval_episodes, MAX_EVAL_ENVS)
        self.eval_envs = [self._env(None) for _ in range(n_eval)]
        first = self.train_envs.envs[0]
        self.obs_dim = int(first.observation_space.shape[0])
        self.action_dim = int(first.action_space.shape[0])
        torch.manual_seed(derive_seed(config.seed, "torch"))  # before the networks' init
        self.agent = make_agent(config.sac, self.obs_dim, self.action_dim, self.device)
        self.capacity = min(config.sac.buffer_size, config.steps)
        self.buffer = ReplayBuffer(self.capacity, self.obs_dim, self.action_dim)
        self.rng = learner_rng(config.seed)
        self.progress = Progress()
        self.eval_seeds = [
            derive_seed(config.seed, "eval_env", j) for j in range(config.eval_episodes)
        ]
        self._start = time.perf_counter()
        self._wall_before = 0.0
        self._saved_at = -1
        self._train_logged_at = -1
        self._collector: Collector | None = None  # made by ``train``, used by ``step``
        self._interval = _Interval()  # the train/ metrics since the last record
        self._before_step = 0  # env_steps before the last step

    def _env(self, reward: RewardSource | None):
        c = self.config
        return make_rl_env(c.embodiment, c.variant, c.frame_stack, c.max_episode_steps, reward)

    def close(self) -> None:
        self.train_envs.close()
        for env in self.eval_envs:
            env.close()

    # -- state -----------------------------------------------------------------------
    def restore(self) -> bool:
        """Load the last checkpoint if there is one; drop the metrics written after it."""
        loaded = load_checkpoint(self.out_dir / CHECKPOINT_DIR)
        if loaded is not None:
            state, self.buffer = loaded.state, loaded.buffer
            for path, reason in loaded.skipped:
                steps = state["progress"]["env_steps"]
                self.on_note(
                    f"warning: {reason}; resuming from {loaded.path.parent / PREVIOUS} "
                    f"(step {steps}) instead, which replaces {path.name}"
                )
            self.agent.load_state_dict(state["agent"])
            self.progress = Progress(**state["progress"])
            self.rng.bit_generator.state = state["learner_rng"]
            torch.set_rng_state(state["torch_rng"])
            if self.device.type == "cuda" and state["cuda_rng"]:
                torch.cuda.set_rng_state_all(state["cuda_rng"])
            if self.buffer.capacity < self.capacity:  # the run was given more steps
                self.buffer = self.buffer.resized(self.capacity)
        last = self.progress.env_steps if loaded is not None else -1
        truncate_metrics(self.out_dir, RL_RUN, last)
        remove_stale_videos(self.out_dir / VIDEOS_DIR)  # a crash mid-write leaves these
        self._wall_before = self.progress.wall_time
        self._start = time.perf_counter()
        return loaded is not None

    def clock(self) -> float:
        return self._wall_before + time.perf_counter() - self._start

    def checkpoint(self) -> None:
        self.progress.wall_time = self.clock()
        state = {
            "format": CHECKPOINT_FORMAT,
            "agent": self.agent.state_dict(),
            "progress": dataclasses.asdict(self.progress),
            "learner_rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "cuda_rng": torch.cuda.get_rng_state_all() if self.device.type == "cuda" else [],
        }
        save_checkpoint(self.out_dir / CHECKPOINT_DIR, state, self.buffer, self.progress.env_steps)
        self._saved_at = self.progress.env_steps

    def metadata(self, finished: bool, resumed_from: int | None) -> None:
        write_metadata(
            self.out_dir,
            {
                "embodiment": self.config.embodiment,
                "reward": self.config.reward,
                "reward_render_size": self.reward.render_size,
                "device": str(self.device),
                "precision": self.agent.precision,  # what `auto` resolved to on this machine
                "obs_dim": self.obs_dim,
                "action_dim": self.action_dim,
                "finished": finished,
                "env_steps": self.progress.env_steps,
                "wall_time": self.progress.wall_time,
                "resumed_from": resumed_from,
            },
        )

    # -- the loop ----------------------------------------------------------------------
    def log(self, record: dict[str, Any]) -> None:
        record = {"step": self.progress.env_steps, "wall_time": self.clock(), **record}
        append_metrics(self.out_dir, record, null_nonfinite=True)
        if self.on_log is not None:
            self.on_log(record)

    def log_train(self, interval: _Interval) -> None:
        extra = {"train/episodes": self.progress.episodes, "train/updates": self.agent.updates}
        self.log({**interval.record(), **extra})
        self._train_logged_at = self.progress.env_steps

    def evaluate(self) -> None:
        def policy(obs: np.ndarray) -> np.ndarray:
            return self.agent.act(obs, deterministic=True)

        step = self.progress.env_steps
        videos = self.out_dir / VIDEOS_DIR

        def on_video(j: int, frames: np.ndarray) -> None:
            write_eval_video(videos / video_name(step, j), frames)

        result = evaluate(
            policy,
            self.eval_envs,
            self.eval_seeds,
            record=self.config.eval_videos,
            video_size=self.config.video_size,
            on_video=on_video,
        )
        self.progress.last_eval = self.progress.env_steps
        self.log(result)

    def finished(self) -> bool:
        """Whether the run has reached ``config.steps`` and evaluated there."""
        p = self.progress
        return p.env_steps >= self.config.steps and p.last_eval == p.env_steps

    def train(self) -> None:
        """Run from the current counters to ``config.steps``, then evaluate and save."""
        c, p, n = self.config, self.progress, self.config.num_envs
        self._collector = Collector(self.train_envs, self.reward)
        self._collector.reset([derive_seed(c.seed, "train_env", i, p.env_steps) for i in range(n)])
        self._interval = _Interval()
        run_steps(self)
        if self._train_logged_at != p.env_steps:  # the final records
            self.log_train(self._interval)
        if p.last_eval != p.env_steps:
            self.evaluate()
        self.save()

    # -- the steps ``run_steps`` drives ------------------------------------------------
    def done(self) -> bool:
        return self.progress.env_steps >= self.config.steps

    def step(self) -> None:
        """Step every env once, store the transitions (up to ``config.steps``), make the
        updates they are owed, and log and evaluate when a cadence is crossed."""
        c, p, n = self.config, self.progress, self.config.num_envs
        collector, interval = self._collector, self._interval
        assert collector is not None, "train() makes the collector"
        if p.env_steps < c.seed_steps:
            actions = self.rng.uniform(-1.0, 1.0, (n, self.action_dim)).astype(np.float32)
        else:
            actions = self.agent.act(collector.obs)
        trans, ended = collector.step(actions)
        kept = min(n, c.steps - p.env_steps)
        ended = [e for e in ended if e.env_index < kept]
        self.buffer.add(
            trans.obs[:kept],
            trans.actions[:kept],
            trans.rewards[:kept],
            trans.next_obs[:kept],
            trans.terminated[:kept],
        )
        before = self._before_step = p.env_steps
        p.env_steps += kept
        p.episodes += len(ended)
        interval.episodes += ended
        if p.env_steps > c.seed_steps:
            p.update_credit += kept * c.updates_per_step
            todo = int(p.update_credit)
            p.update_credit -= todo
            for _ in range(todo):
                interval.add(self.agent.update(self.buffer.sample(c.sac.batch_size, self.rng)))
        if _crossed(before, p.env_steps, c.log_every):
            self.log_train(interval)
        if _crossed(before, p.env_steps, c.eval_every):
            self.evaluate()

    def save_due(self) -> bool:
        return _crossed(self._before_step, self.progress.env_steps, self.config.checkpoint_every)

    def save(self) -> None:
        """A checkpoint at this step, unless one was saved here already."""
        if self._saved_at != self.progress.env_steps:
            self.checkpoint()


def train_sac(
    config: RLConfig,
    out_dir: Path,
    reward_model: FrameReward | None = None,
    on_log: LogCallback | None = None,
    on_start: Callable[[], None] | None = None,
    on_note: Callable[[str], None] | None = None,
) -> Path:
    """Train (or resume) the run of ``config`` in ``out_dir``; return ``out_dir``.

    ``reward_model`` serves the learned kinds (else ``config.reward_run`` is loaded);
    ``on_log`` receives every metrics record as it is written; ``on_start`` is called
    once every check passed and the checkpoint (if any) is loaded, so that a caller
    announces a run only when it is going to train; ``on_note`` gets warning lines (a
    corrupt newest checkpoint passed over). A finished run called again with
    the same ``steps`` writes nothing; with more steps it trains on.
    """
    out_dir = Path(out_dir)
    config = absolute_paths(config)  # the stored config reads the same from anywhere
    # All three fail before any file is written: the folder is made only under its lock.
    reward = make_reward(config, reward_model, resolve_device(config.device))
    _check_folder(out_dir, config)
    device = resolve_device(config.device)
    # The run seeds torch's global generator (the policy samples from it) and may set the
    # thread count: both are the caller's again afterwards.
    rng_devices = [device.index or 0] if device.type == "cuda" else []
    claim = functools.partial(_claim_folder, out_dir, config)
    with (
        caller_torch_state(config.torch_threads, rng_devices),
        claimed_folder(out_dir, "train-rl", claim),
    ):
        _train(config, out_dir, reward, on_log, on_start, on_note)
    return out_dir


def _check_folder(out_dir: Path, config: RLConfig) -> None:
    """Refuse a folder holding another run (settings other than ``RESUMABLE_FIELDS``) or
    foreign files; writes nothing."""
    if (out_dir / CONFIG_FILE).exists():
        saved = absolute_paths(read_config(out_dir, RL_RUN))
        changed = settings_diff(saved.fingerprint(), absolute_paths(config).fingerprint())
        if changed:
            raise RunError(
                f"{out_dir} holds a run with other settings ({', '.join(changed)}); only "
                f"{', '.join(sorted(RESUMABLE_FIELDS))} may change on resume"
            )
    elif has_entries(out_dir):
        raise RunError(f"{out_dir} is not empty and holds no {CONFIG_FILE}: not an RL run folder")


def _claim_folder(out_dir: Path, config: RLConfig) -> None:
    """Under the folder's lock (which made it): ``_check_folder`` again, since another
    process may have claimed the folder since the first check, then write config.yaml."""
    _check_folder(out_dir, config)
    out_dir.mkdir(parents=True, exist_ok=True)
    config.save_yaml(out_dir / CONFIG_FILE)


def _train(
    config: RLConfig,
    out_dir: Path,
    reward: RewardSource,
    on_log: LogCallback | None,
    on_start: Callable[[], None] | None,
    on_note: Callable[[str], None] | None,
) -> None:
    run = _Run(config, out_dir, reward, on_log, on_note)
    try:
        resumed_from = run.progress.env_steps if run.restore() else None
        if on_start is not None:
            on_start()
        if run.finished():
            return
        run.metadata(finished=False, resumed_from=resumed_from)
        run.train()
        run.metadata(finished=True, resumed_from=resumed_from)
    finally:
        run.close()
