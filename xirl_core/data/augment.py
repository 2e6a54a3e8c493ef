"""Per-video augmentation of float frames (T, 3, H, W) in [0, 1], in plain torch.

Each op draws its random parameters once per video, from the ``torch.Generator`` it is
given, and applies them to all T frames: TCC aligns frames across videos, so the
frames of one video must stay consistent with each other (spec: Sampling, "one random
draw per video"). The default values are the spec's (the reference code's):

| op | parameters | probability |
|---|---|---|
| random resized crop | area scale (0.8, 1.0), aspect ratio (0.75, 1.333), back to H x W | 1 |
| colour jitter | brightness 0.4, contrast 0.4, saturation 0.1, hue 0.1, random order | 0.8 |
| to gray | ITU-R 601 luma, 3 channels kept | 0.2 |
| gaussian blur | kernel 13 px and sigma 1-2 at 112 px, scaled to the frame size | 0.2 |

The parameter draws follow torchvision's definitions (``RandomResizedCrop``,
``ColorJitter``): factors uniform in [max(0, 1 - x), 1 + x], hue a shift of the HSV
hue in [-h, h] of a turn, done through an RGB -> HSV -> RGB round trip as torchvision
does (not a YIQ rotation, whose hue is not the same angle). torchvision itself is not
used: it does not import beside this torch.

Evaluation, the goal embedding and the reward never augment (``xirl_core.preprocess``).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F

# ITU-R 601-2 luma weights (as torchvision's rgb_to_grayscale).
LUMA = (0.299, 0.587, 0.114)
# The reference blurs 112 px frames with a 13 px kernel; we scale both from there.
BLUR_REFERENCE_SIZE = 112


def uniform(gen: torch.Generator, low: float, high: float) -> float:
    """One float uniform in [low, high) from ``gen``."""
    return low + (high - low) * float(torch.rand((), generator=gen))


class VideoOp(abc.ABC):
    """Public ``__call__``: with probability ``p`` apply ``_apply`` to the whole video."""

    def __init__(self, p: float) -> None:
        self.p = p

    def __call__(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        # The coin is drawn even when p is 0 or 1, so one op's settings never shift
        # the random draws of the ops after it.
        if float(torch.rand((), generator=gen)) >= self.p:
            return video
        return self._apply(video, gen)

    @abc.abstractmethod
    def _apply(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """(T, 3, H, W) -> (T, 3, H, W), one parameter draw for all T frames."""


class RandomResizedCrop(VideoOp):
    """Crop a random area share ``scale`` and aspect ``ratio``, resize back to H x W."""

    def __init__(
        self,
        scale: tuple[float, float] = (0.8, 1.0),
        ratio: tuple[float, float] = (0.75, 4 / 3),
        p: float = 1.0,
    ) -> None:
        super().__init__(p)
        self.scale = scale
        self.ratio = ratio

    def box(self, height: int, width: int, gen: torch.Generator) -> tuple[int, int, int, int]:
        """(top, left, h, w), torchvision's rule: 10 tries, then a centred crop."""
        area = height * width
        log_lo, log_hi = math.log(self.ratio[0]), math.log(self.ratio[1])
        for _ in range(10):
            target = area * uniform(gen, *self.scale)
            aspect = math.exp(uniform(gen, log_lo, log_hi))
            w = round(math.sqrt(target * aspect))
            h = round(math.sqrt(target / aspect))
            if 0 < w <= width and 0 < h <= height:
                top = int(torch.randint(0, height - h + 1, (), generator=gen))
                left = int(torch.randint(0, width - w + 1, (), generator=gen))
                return top, left, h, w
        in_ratio = width / height
        if in_ratio < self.ratio[0]:
            w, h = width, round(width / self.ratio[0])
        elif in_ratio > self.ratio[1]:
            h, w = height, round(height * self.ratio[1])
        else:
            w, h = width, height
        return (height - h) // 2, (width - w) // 2, h, w

    def _apply(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        height, width = video.shape[-2:]
        top, left, h, w = self.box(height, width, gen)
        crop = video[..., top : top + h, left : left + w]
        return F.interpolate(crop, size=(height, width), mode="bilinear", align_corners=False)


def rgb_to_gray(video: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) -> (..., 1, H, W) luma."""
    r, g, b = video.unbind(-3)
    return (LUMA[0] * r + LUMA[1] * g + LUMA[2] * b).unsqueeze(-3)


def blend(a: torch.Tensor, b: torch.Tensor, factor: float) -> torch.Tensor:
    """factor * a + (1 - factor) * b, clamped to [0, 1] (torchvision's _blend)."""
    return (factor * a + (1.0 - factor) * b).clamp_(0.0, 1.0)


def rgb_to_hsv(video: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) RGB in [0, 1] -> HSV, hue in [0, 1) turns."""
    r, g, b = video.unbind(-3)
    maxc, _ = video.max(dim=-3)
    minc, _ = video.min(dim=-3)
    chroma = maxc - minc
    gray = chroma == 0
    safe_chroma = torch.where(gray, torch.ones_like(chroma), chroma)
    sat = torch.where(gray, torch.zeros_like(chroma), chroma / torch.where(gray, 1.0, maxc))
    rc, gc, bc = (maxc - r) / safe_chroma, (maxc - g) / safe_chroma, (maxc - b) / safe_chroma
    hue = torch.where(maxc == r, bc - gc, torch.where(maxc == g, 2.0 + rc - bc, 4.0 + gc - rc))
    hue = torch.where(gray, torch.zeros_like(hue), (hue / 6.0) % 1.0)
    return torch.stack([hue, sat, maxc], dim=-3)


def hsv_to_rgb(video: torch.Tensor) -> torch.Tensor:
    """Inverse of ``rgb_to_hsv``."""
    h, s, v = video.unbind(-3)
    h6 = h * 6.0
    sector = torch.floor(h6)
    f = h6 - sector
    sector = sector.long() % 6
    p = v * (1.0 - s)
    q = v * (1.0 - s * f)
    t = v * (1.0 - s * (1.0 - f))
    # (r, g, b) per hue sector 0..5
    table = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)]
    out = torch.zeros_like(video)
    for k, rgb in enumerate(table):
        mask = (sector == k).unsqueeze(-3)
        out = torch.where(mask, torch.stack(rgb, dim=-3), out)
    return out.clamp_(0.0, 1.0)


def adjust_brightness(video: torch.Tensor, factor: float) -> torch.Tensor:
    return blend(video, torch.zeros_like(video), factor)


def adjust_contrast(video: torch.Tensor, factor: float) -> torch.Tensor:
    # torchvision blends with the mean luma of each image (here: of each frame).
    mean = rgb_to_gray(video).mean(dim=(-3, -2, -1), keepdim=True)
    return blend(video, mean, factor)


def adjust_saturation(video: torch.Tensor, factor: float) -> torch.Tensor:
    return blend(video, rgb_to_gray(video), factor)


def adjust_hue(video: torch.Tensor, shift: float) -> torch.Tensor:
    """Rotate the HSV hue by ``shift`` turns."""
    if shift == 0.0:
        return video
    hsv = rgb_to_hsv(video)
    hue = (hsv[..., 0:1, :, :] + shift) % 1.0
    return hsv_to_rgb(torch.cat([hue, hsv[..., 1:, :, :]], dim=-3))


# ColorJitter's four adjustments, in the order of its factors.
JITTER_OPS = (adjust_brightness, adjust_contrast, adjust_saturation, adjust_hue)


class ColorJitter(VideoOp):
    """Brightness, contrast, saturation and hue, in a random order, as torchvision."""

    def __init__(
        self,
        brightness: float = 0.4,
        contrast: float = 0.4,
        saturation: float = 0.1,
        hue: float = 0.1,
        p: float = 0.8,
    ) -> None:
        super().__init__(p)
        self.brightness = brightness
        self.contrast = contrast
        self.saturation = saturation
        self.hue = hue

    def _apply(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        factors = [
            uniform(gen, max(0.0, 1 - self.brightness), 1 + self.brightness),
            uniform(gen, max(0.0, 1 - self.contrast), 1 + self.contrast),
            uniform(gen, max(0.0, 1 - self.saturation), 1 + self.saturation),
            uniform(gen, -self.hue, self.hue),
        ]
        for op in torch.randperm(4, generator=gen).tolist():
            video = JITTER_OPS[op](video, factors[op])
        return video


class RandomGray(VideoOp):
    """Replace the colours by their luma, three channels kept."""

    def _apply(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        return rgb_to_gray(video).expand_as(video).contiguous()


def blur_kernel_size(image_size: int, kernel_at_reference: int = 13) -> int:
    """The odd kernel size that covers the same share of the frame as 13 px at 112 px."""
    k = round(kernel_at_reference * image_size / BLUR_REFERENCE_SIZE)
    return max(3, k if k % 2 == 1 else k + 1)


class GaussianBlur(VideoOp):
    """Separable gaussian blur; kernel and sigma scaled from their 112 px values."""

    def __init__(
        self,
        kernel_at_reference: int = 13,
        sigma: tuple[float, float] = (1.0, 2.0),
        p: float = 0.2,
    ) -> None:
        super().__init__(p)
        self.kernel_at_reference = kernel_at_reference
        self.sigma = sigma

    def _apply(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        size = video.shape[-1]
        scale = size / BLUR_REFERENCE_SIZE
        sigma = uniform(gen, *self.sigma) * scale
        k = blur_kernel_size(size, self.kernel_at_reference)
        x = torch.arange(k, dtype=video.dtype, device=video.device) - (k - 1) / 2
        w = torch.exp(-0.5 * (x / sigma) ** 2)
        w = w / w.sum()
        lead = video.shape[:-3]
        flat = video.reshape(-1, 3, *video.shape[-2:])
        pad = k // 2
        flat = F.pad(flat, (pad, pad, pad, pad), mode="reflect")
        flat = F.conv2d(flat, w.view(1, 1, 1, k).expand(3, 1, 1, k), groups=3)
        flat = F.conv2d(flat, w.view(1, 1, k, 1).expand(3, 1, k, 1), groups=3)
        return flat.reshape(*lead, 3, *video.shape[-2:])


class VideoAugment:
    """A sequence of ops, each applied to a whole video with its own draw."""

    def __init__(self, ops: Sequence[VideoOp]) -> None:
        self.ops = list(ops)

    def __call__(self, video: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """(T, 3, H, W) -> (T, 3, H, W)."""
        for op in self.ops:
            video = op(video, gen)
        return video

    def batch(self, videos: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """(B, T, 3, H, W): each video augmented with its own draws."""
        if not self.ops:
            return videos
        return torch.stack([self(v, gen) for v in videos])
