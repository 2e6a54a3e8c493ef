"""The learned reward: ``embed_goal``, ``load_reward`` (its kinds), ``embed_video``."""

from xirl_core.reward.distances import DISTANCES
from xirl_core.reward.embed import embed_video
from xirl_core.reward.files import GOAL_FILE, REWARD_FILE
from xirl_core.reward.goal import checkpoint_reward, describe_reward, embed_goal
from xirl_core.reward.model import (
    REWARD_KINDS,
    GoalDistanceReward,
    GoalProbabilityReward,
    RewardModel,
    load_reward,
)

__all__ = [
    "DISTANCES",
    "GOAL_FILE",
    "REWARD_FILE",
    "REWARD_KINDS",
    "GoalDistanceReward",
    "GoalProbabilityReward",
    "RewardModel",
    "checkpoint_reward",
    "describe_reward",
    "embed_goal",
    "embed_video",
    "load_reward",
]
