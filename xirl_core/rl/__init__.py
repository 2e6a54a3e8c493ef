"""Policy learning: SAC on X-MAGICAL state envs with env, hand-made or learned rewards.

``train_sac(config, out_dir, reward_model=None)`` is the entry point; the pieces it
is built from (envs, wrappers, reward sources, collector, buffer, SAC, evaluation)
are importable on their own.

Differences from the reference implementation (docs/design/rl.md):
- A time-limit truncation bootstraps; only a real termination (none in SweepToTop)
  cuts the critic target. The buffer stores ``terminated`` only.
- Learned rewards are computed for all ``num_envs`` envs in one reward-model call
  per step, from the render of each s_{t+1} taken before any reset; no transition
  is dropped (the reference lost about 1 in 65).
- Reward kinds: ``env``, ``learned``, ``learned+env`` (the reference discarded the
  env reward) and the hand-made ``debris_height``.
- ``eval/return`` is the return of the env's sparse reward whatever the training
  reward, so it compares across kinds; ``eval/success`` is the paper's metric.
- Runs resume from ``checkpoints/latest.pt`` with their replay buffer.
"""

from xirl_core.rl.buffer import Batch, ReplayBuffer
from xirl_core.rl.collector import Collector, EpisodeEnd, Transitions
from xirl_core.rl.envs import EnvBatch, VectorStep, make_rl_env
from xirl_core.rl.evaluate import evaluate
from xirl_core.rl.rewards import (
    LEARNED_KINDS,
    REWARDS,
    FrameReward,
    LearnedReward,
    RewardSource,
    make_reward_source,
)
from xirl_core.rl.sac import SAC, critic_target
from xirl_core.rl.train import make_agent, make_reward, resolve_device, train_sac
from xirl_core.rl.wrappers import DebrisHeightReward, StackStates, debris_height

__all__ = [
    "LEARNED_KINDS",
    "REWARDS",
    "SAC",
    "Batch",
    "Collector",
    "DebrisHeightReward",
    "EnvBatch",
    "EpisodeEnd",
    "FrameReward",
    "LearnedReward",
    "ReplayBuffer",
    "RewardSource",
    "StackStates",
    "Transitions",
    "VectorStep",
    "critic_target",
    "debris_height",
    "evaluate",
    "make_agent",
    "make_reward",
    "make_reward_source",
    "make_rl_env",
    "resolve_device",
    "train_sac",
]
