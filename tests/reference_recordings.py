"""Where the recordings of the original X-MAGICAL are, for the tests that replay them.

They are kept outside the repository; ``XMAGICAL_REFS`` points at them, by default the
``shared/refs/xmagical`` folder beside the checkout. Tests that need them skip, saying
why, when they are absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REFS = Path(
    os.environ.get(
        "XMAGICAL_REFS", Path(__file__).resolve().parents[2] / "shared" / "refs" / "xmagical"
    )
)


def require_refs(sub: str) -> Path:
    folder = REFS / sub
    if not folder.is_dir() or not any(folder.iterdir()):
        pytest.skip(f"no recordings of the original X-MAGICAL in {folder} (set XMAGICAL_REFS)")
    return folder
