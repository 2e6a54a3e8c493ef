"""One expert episode, recorded with what the strategy checks need: when each block
entered the goal, the actions, and how often a fast-moving block was held closed.

Shared by the expert tests and ``benchmarks/expert_demos.py``, which prints the table
of docs/experts.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xmagical.experts.noise import DEFAULT_NOISE
from xmagical.experts.registry import make_policy
from xmagical.registration import make_env

HORIZON = 300
FAST = 0.03  # a block moving this far in one step is being pushed or carried


@dataclass
class Rollout:
    length: int | None  # the step the task was solved at; None if never
    entered: list[int | None]  # the step each block entered the goal
    actions: np.ndarray
    moving: int  # steps x blocks moving fast
    moving_closed: int  # of those, with the gripper's fingers closed

    def together(self, within: int = 3) -> int:
        """The most blocks that entered the goal within ``within`` steps of each other."""
        steps = sorted(t for t in self.entered if t is not None)
        return max((sum(1 for u in steps if t <= u <= t + within) for t in steps), default=0)


def rollout(
    embodiment: str, seed: int, noise: float = DEFAULT_NOISE, horizon: int = HORIZON
) -> Rollout:
    """One TestLayout episode with the horizon lifted to ``horizon``; stops when solved.
    The expert's generator is seeded from ``seed`` too, so an episode is fixed by it."""
    env = make_env(embodiment, max_episode_steps=horizon)
    u = env.unwrapped
    policy = make_policy("scripted", embodiment, noise)
    env.reset(seed=seed)
    policy.reset(u, np.random.default_rng(seed + 12345))
    entered: list[int | None] = [None] * len(u.debris)
    actions, moving_closed, moving = [], 0, 0
    prev = [tuple(d.body.position) for d in u.debris]
    length = None
    for t in range(1, horizon + 1):
        action = policy.act(u)
        actions.append(action)
        _, _, _, _, info = env.step(action)
        for i, d in enumerate(u.debris):
            if entered[i] is None and d.in_goal():
                entered[i] = t
            pos = tuple(d.body.position)
            if np.hypot(pos[0] - prev[i][0], pos[1] - prev[i][1]) > FAST:
                moving += 1
                moving_closed += embodiment == "gripper" and u.robot.finger_width() < 0.9
            prev[i] = pos
        if info["eval_score"] == 1.0:
            length = t
            break
    return Rollout(length, entered, np.array(actions), moving, moving_closed)
