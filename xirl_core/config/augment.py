"""Settings of the per-video training augmentation (``xirl_core.data.augment``).

One sub-model per op, so each lever can be moved on its own (``--set
augment.blur.p=0``); ``enabled: false`` turns them all off. Defaults are the reference
code's values (the paper's text has crop scale 0.6-1.0; docs/design/method.md,
"Augmentation").
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from xirl_core.config.base import XirlConfig

Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Range = tuple[float, float]


def _check_range(name: str, value: Range, low: float = 0.0) -> None:
    if not low <= value[0] <= value[1]:
        raise ValueError(f"{name} must be an increasing pair >= {low}, got {value}")


class CropConfig(XirlConfig):
    """Random resized crop, back to the input size."""

    p: Probability = Field(1.0, description="Probability of cropping a video.")
    scale: Range = Field((0.8, 1.0), description="Range of the crop's share of the frame area.")
    ratio: Range = Field((0.75, 1.333), description="Range of the crop's aspect ratio (w / h).")

    @model_validator(mode="after")
    def _ranges(self) -> CropConfig:
        _check_range("crop.scale", self.scale)
        _check_range("crop.ratio", self.ratio, low=1e-3)
        if self.scale[1] > 1.0 or self.scale[0] <= 0.0:
            raise ValueError(f"crop.scale must lie in (0, 1], got {self.scale}")
        return self


class ColorJitterConfig(XirlConfig):
    """Brightness, contrast, saturation and hue jitter, in a random order."""

    p: Probability = Field(0.8, description="Probability of jittering a video's colours.")
    brightness: float = Field(0.4, ge=0.0, description="Brightness factor in [1 - x, 1 + x].")
    contrast: float = Field(0.4, ge=0.0, description="Contrast factor in [1 - x, 1 + x].")
    saturation: float = Field(0.1, ge=0.0, description="Saturation factor in [1 - x, 1 + x].")
    hue: float = Field(0.1, ge=0.0, le=0.5, description="HSV hue shift in [-x, x] turns.")


class GrayConfig(XirlConfig):
    """Replace colours by luma."""

    p: Probability = Field(0.2, description="Probability of turning a video gray.")


class BlurConfig(XirlConfig):
    """Gaussian blur, sized relative to the frame (13 px, sigma 1-2 at 112 px)."""

    p: Probability = Field(0.2, description="Probability of blurring a video.")
    kernel_at_112: int = Field(
        13, ge=1, description="Kernel size at 112 px; scaled to the image size (kept odd)."
    )
    sigma: Range = Field((1.0, 2.0), description="Sigma range at 112 px; scaled likewise.")

    @model_validator(mode="after")
    def _ranges(self) -> BlurConfig:
        _check_range("blur.sigma", self.sigma, low=1e-3)
        return self


class AugmentConfig(XirlConfig):
    """Training-time augmentation; evaluation, the goal and the reward never augment."""

    enabled: bool = Field(True, description="Augment training videos at all.")
    crop: CropConfig = Field(default_factory=CropConfig, description="Random resized crop.")
    color_jitter: ColorJitterConfig = Field(
        default_factory=ColorJitterConfig, description="Colour jitter."
    )
    gray: GrayConfig = Field(default_factory=GrayConfig, description="Random grayscale.")
    blur: BlurConfig = Field(default_factory=BlurConfig, description="Random gaussian blur.")
