"""Settings of ``xirl collect``: which demos to generate, how, and where to write them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import (
    EMBODIMENTS,
    EmbodimentList,
    ImageSize,
    Seed,
    VariantName,
    View,
    canonical_name,
)
from xmagical.experts import POLICIES


def _policy(value: Any) -> str:
    return canonical_name("policy", value, list(POLICIES))


PolicyName = Annotated[str, BeforeValidator(_policy)]
VideoFormat = Literal["png", "mp4"]

# Settings that do not change what a demo contains: a dataset folder may be resumed or
# extended with other values of these (and with other embodiments).
RUN_ONLY_FIELDS: frozenset[str] = frozenset(
    {"embodiments", "num_demos", "out", "workers", "overwrite"}
)


class CollectConfig(XirlConfig):
    """One ``xirl collect`` run. Demo ``i`` of an embodiment depends only on the generator
    settings (``generator_settings``), the embodiment and ``i``; never on ``workers``."""

    embodiments: EmbodimentList = Field(
        default_factory=lambda: list(EMBODIMENTS),
        description="Embodiments to collect, comma-separated (gripper, shortstick, "
        "mediumstick, longstick).",
    )
    num_demos: int = Field(
        1000, ge=0, description="Demos per embodiment (train and valid together)."
    )
    valid_fraction: float = Field(
        0.1, ge=0.0, lt=1.0, description="Share of each embodiment's demos put in valid/."
    )
    out: Path = Field(Path("data/xmagical"), description="Dataset folder to write.")
    seed: Seed = Field(0, description="Base seed; fixes every scene, expert and split.")
    image_size: ImageSize = Field(384, description="Side of the square frames, in pixels.")
    view: View = Field("allo", description="Camera: allo (whole arena) or ego (follows the agent).")
    variant: VariantName = Field(
        "TestLayout", description="X-MAGICAL task variant (Demo, TestLayout, TestShape, ...)."
    )
    policy: PolicyName = Field(
        "scripted",
        description="scripted (the embodiment's expert; keeps solved demos only) or random "
        "(keeps every episode).",
    )
    noise: float = Field(
        0.1, ge=0.0, le=1.0, description="Expert action noise level; 0 = deterministic expert."
    )
    max_steps: int = Field(
        300, ge=1, description="Step cap of one episode while collecting (the task never ends)."
    )
    max_attempts: int = Field(
        20, ge=1, description="Episodes tried per demo before giving it up (scripted policy)."
    )
    format: VideoFormat = Field(
        "png", description="png (a folder of frames per demo) or mp4 (one video file per demo)."
    )
    workers: int = Field(1, ge=1, le=256, description="Worker processes (1 = in this process).")
    overwrite: bool = Field(
        False, description="Delete an existing dataset in --out first, whatever its settings."
    )

    def generator_settings(self) -> dict[str, Any]:
        """The settings a dataset folder must keep for its demos to stay comparable."""
        return {k: v for k, v in self.to_dict().items() if k not in RUN_ONLY_FIELDS}
