"""xirl's library: data, models, losses, training, rewards, RL. Never imports the CLI.

``from xirl_core import load_reward`` works, but lazily (PEP 562): importing
``xirl_core`` alone does not import torch, so commands that need no model start fast.
"""

from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("xirl")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

# name -> module that defines it, imported on first access
_LAZY = {
    "load_reward": "xirl_core.reward",
    "embed_goal": "xirl_core.reward",
    "embed_video": "xirl_core.reward",
    "RewardModel": "xirl_core.reward",
    "preprocess_frames": "xirl_core.preprocess",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'xirl_core' has no attribute {name!r}")
