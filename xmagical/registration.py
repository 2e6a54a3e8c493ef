"""The 96 gymnasium IDs, and a helper that builds an env without spelling one."""

from __future__ import annotations

import gymnasium as gym

from xmagical.embodiments import EMBODIMENTS
from xmagical.render import VIEWS
from xmagical.sweep_to_top import OBSERVATIONS, _choice
from xmagical.variants import VARIANTS

NAMESPACE = "xmagical"
ENTRY_POINT = "xmagical.sweep_to_top:SweepToTopEnv"
EMBODIMENT_NAMES: tuple[str, ...] = tuple(EMBODIMENTS)
HORIZONS = {"gripper": 100, "shortstick": 100, "mediumstick": 100, "longstick": 50}


def env_name(
    embodiment: str, observation: str = "state", view: str = "allo", variant: str = "TestLayout"
) -> str:
    """The registered ID (with namespace) of one combination; validates every part."""
    emb = _choice("embodiment", embodiment, list(EMBODIMENTS))
    obs = _choice("observation", observation, OBSERVATIONS)
    vw = _choice("view", view, VIEWS)
    var = _choice("variant", variant, list(VARIANTS))
    return (
        f"{NAMESPACE}/SweepToTop-{emb.capitalize()}-{obs.capitalize()}-{vw.capitalize()}-{var}-v0"
    )


def all_env_ids() -> list[str]:
    return [
        env_name(e, o, v, var)
        for e in EMBODIMENT_NAMES
        for o in OBSERVATIONS
        for v in VIEWS
        for var in VARIANTS
    ]


def register_envs() -> None:
    for emb in EMBODIMENT_NAMES:
        for obs in OBSERVATIONS:
            for view in VIEWS:
                for var in VARIANTS:
                    env_id = env_name(emb, obs, view, var)
                    if env_id in gym.registry:
                        continue
                    gym.register(
                        id=env_id,
                        entry_point=ENTRY_POINT,
                        max_episode_steps=HORIZONS[emb],
                        kwargs=dict(embodiment=emb, observation=obs, view=view, variant=var),
                    )


def make_env(
    embodiment: str,
    observation: str = "state",
    view: str = "allo",
    variant: str = "TestLayout",
    **kwargs,
) -> gym.Env:
    """``gymnasium.make`` of the registered env for these four choices.

    Extra keyword arguments go to ``gymnasium.make``: ``resolution``,
    ``render_mode``, ``max_episode_steps`` (to lift the horizon)...
    """
    return gym.make(env_name(embodiment, observation, view, variant), **kwargs)
