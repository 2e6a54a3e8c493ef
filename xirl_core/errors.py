"""The exceptions xirl_core raises for problems a user can fix.

Every message is one line that names the offending path, key or value and says what
was expected, so the CLI can print it as is (and never a traceback).
"""


class XirlError(Exception):
    """Base class of xirl's user-facing errors: bad input, bad files, refused actions."""


class DatasetError(XirlError):
    """A dataset folder or one of its videos is missing, empty or unreadable."""


class CollectError(XirlError):
    """``collect`` refused to run: unwritable folder, settings that differ, a held lock."""


class FramesError(XirlError):
    """Frames handed to the encoder are not uint8 RGB of shape (N, H, W, 3)."""


class RunError(XirlError):
    """A run folder is missing a file, holds a different config, or cannot be resumed."""


class RewardError(RunError):
    """A run has no usable reward: no ``reward.json``, or a checkpoint that changed since."""


class CorruptCheckpointError(RunError):
    """A checkpoint file that exists but does not load (truncated, overwritten, damaged)."""
