"""The learned reward: goal embedding (``embed_goal``), ``load_reward``, ``embed_video``."""

from xirl_core.reward.distances import DISTANCES
from xirl_core.reward.embed import embed_video
from xirl_core.reward.goal import GOAL_FILE, REWARD_FILE, embed_goal
from xirl_core.reward.model import RewardModel, load_reward

__all__ = [
    "DISTANCES",
    "GOAL_FILE",
    "REWARD_FILE",
    "RewardModel",
    "embed_goal",
    "embed_video",
    "load_reward",
]
