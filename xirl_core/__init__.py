"""xirl's library: data, models, losses, training, rewards, RL. Never imports the CLI."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("xirl")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

__all__ = ["__version__"]
