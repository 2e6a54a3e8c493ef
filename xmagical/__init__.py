"""X-MAGICAL SweepToTop on pymunk 7 and gymnasium 1.x.

``import xmagical`` registers the 96 IDs
``xmagical/SweepToTop-{Gripper|Shortstick|Mediumstick|Longstick}-{State|Pixels}-
{Allo|Ego}-{Demo|TestLayout|TestShape|TestColor|TestDynamics|TestAll}-v0``.
"""

from xmagical.errors import XMagicalError
from xmagical.physics import PHYSICS_VERSION
from xmagical.registration import (
    EMBODIMENT_NAMES,
    HORIZONS,
    all_env_ids,
    env_name,
    make_env,
    register_envs,
)
from xmagical.sweep_to_top import SweepToTopEnv
from xmagical.variants import VARIANTS

register_envs()

__all__ = [
    "EMBODIMENT_NAMES",
    "PHYSICS_VERSION",
    "HORIZONS",
    "VARIANTS",
    "SweepToTopEnv",
    "XMagicalError",
    "all_env_ids",
    "env_name",
    "make_env",
]
