"""Settings of ``xirl visualize dataset``: the paper's Fig. 2 heat maps of a dataset."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import Split


class VisualizeDatasetConfig(XirlConfig):
    """Where the agent and the debris went, per embodiment, from each demo's states.npy."""

    dataset: Path = Field(description="Dataset folder (holds train/ and valid/).")
    out: Path = Field(description="Image file to write (.png, .pdf, .svg...).")
    split: Split | None = Field(None, description="Only this split (default: train and valid).")
    bins: int = Field(64, ge=4, le=1024, description="Heat-map cells per side of the arena.")
    sample: int = Field(0, ge=0, description="Which demo (in listing order) to draw as the path.")
