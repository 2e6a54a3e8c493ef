"""Per-video augmentation of float frames (T, 3, H, W) in [0, 1], in plain torch.

Each op draws its random parameters once per video, from the ``torch.Generator`` it is
given, and applies them to all T frames: TCC aligns frames across videos, so the
frames of one video must stay consistent with each other (docs/design/method.md,
"Augmentation"). The default values are the reference code's:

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

Speed: a training batch (B videos of T frames) goes through here on every step, so
the ops are written for few full passes over the frames, all plain torch (CPU or GPU):
the crop resizes all frames and channels as the channels of one image (PyTorch's
separable bilinear kernel), the HSV round trip of the hue shift is fused into closed
forms without branches (``torch.where`` is several times slower than arithmetic on the
CPU), the blur is two matmuls with banded matrices that hold the reflect padding. The
results equal the plain formulations (``F.interpolate`` of the crop, the per-sector
HSV formulas, ``F.pad`` + ``F.conv2d``) to float rounding, and the random draws are
the same ones in the same order.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from functools import lru_cache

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
        return resized_crop(video, top, left, h, w, (height, width))


def resized_crop(
    video: torch.Tensor, top: int, left: int, h: int, w: int, size: tuple[int, int]
) -> torch.Tensor:
    """``video[..., top : top + h, left : left + w]`` resized to ``size``, bilinear.

    The same as ``F.interpolate(crop, size, mode="bilinear", align_corners=False)``
    (no antialias), with all frames and channels passed as the channels of a single
    image: PyTorch's CPU kernel then takes its separable path (one 1-D pass per axis),
    which it skips for 3-channel images on one thread, several times slower here.
    """
    crop = video[..., top : top + h, left : left + w]
    flat = crop.reshape(1, -1, h, w)  # a view for a contiguous video
    out = F.interpolate(flat, size=size, mode="bilinear", align_corners=False)
    return out.view(*video.shape[:-2], *size)


def luma(video: torch.Tensor, scale: float = 1.0) -> torch.Tensor:
    """(..., 3, H, W) -> (..., H, W): ``scale`` times the ITU-R 601 luma."""
    r, g, b = video.unbind(-3)
    out = torch.mul(r, LUMA[0] * scale)
    return out.add_(g, alpha=LUMA[1] * scale).add_(b, alpha=LUMA[2] * scale)


def rgb_to_gray(video: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) -> (..., 1, H, W) luma."""
    return luma(video).unsqueeze(-3)


def blend(a: torch.Tensor, b: torch.Tensor, factor: float) -> torch.Tensor:
    """factor * a + (1 - factor) * b, clamped to [0, 1] (torchvision's _blend)."""
    return (factor * a + (1.0 - factor) * b).clamp_(0.0, 1.0)


def _hue_max_min_chroma(
    video: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(..., 3, H, W) RGB -> (hue - 3, max, min, chroma), each (..., H, W); the hue in
    sixths of a turn, so hue - 3 lies in [-3, 3].

    With max M, min m and chroma c = M - m, torchvision's per-sector hue, (g - b) / c
    where red is the max, 2 + (b - r) / c where green is, else 4 + (r - g) / c (mod 6),
    has the closed form ``3 -+ (2M - m + r - g - b) / c``: minus where g >= b (hue in
    [0, 3]), plus where b > g (its sign; where b == g the hue is 0 or 3 either way).
    Gray pixels (c = 0) get hue 0.
    """
    r, g, b = video.unbind(-3)
    maxc = video.amax(dim=-3)
    minc = video.amin(dim=-3)
    chroma = maxc - minc
    # The numerator as (M - g) + (r - b) + c: every term is at most c, so it is exact
    # to a few ulps of c and the hue to a few ulps, also for a small chroma.
    hue = torch.sub(maxc, g)
    part = torch.sub(r, b)
    hue.add_(part).add_(chroma)
    hue.copysign_(torch.sub(b, g, out=part)).div_(chroma)
    # A gray pixel's numerator is 0 too: 0 / 0 = nan -> hue - 3 = -3.
    return hue.nan_to_num_(-3.0), maxc, minc, chroma


def _rgb_from_hue(
    hue: torch.Tensor,
    maxc: torch.Tensor,
    minc: torch.Tensor,
    chroma: torch.Tensor,
    offset: float = 0.0,
) -> torch.Tensor:
    """RGB (..., 3, H, W) from hue (in sixths of a turn: ``hue + offset`` in [0, 6]),
    max, min and chroma.

    The closed form of the six per-sector formulas: a channel is at the max within one
    sixth of a turn of its own hue (red 0, green 2, blue 4), at the min beyond two,
    linear between. So with ``u = clamp(d - 1, 0, 1)``, green and blue are
    ``max - chroma * u`` for d their hue distance, and red is ``min + chroma * u`` for
    d the distance to cyan (3). ``|hue + offset - c|``, c = 2, 4, 3, is that distance
    on the circle except where both are over 2 (u is 1 either way): no wrap is needed.
    """
    out = torch.empty((*hue.shape[:-2], 3, *hue.shape[-2:]), dtype=hue.dtype, device=hue.device)
    u = torch.empty_like(hue)
    for channel, (centre, base, sign) in enumerate(
        ((3.0, minc, 1.0), (2.0, maxc, -1.0), (4.0, maxc, -1.0))
    ):
        torch.sub(hue, centre - offset, out=u).abs_().sub_(1.0).clamp_(0.0, 1.0)
        torch.addcmul(base, chroma, u, value=sign, out=out.select(-3, channel))
    return out.clamp_(0.0, 1.0)


def adjust_brightness(video: torch.Tensor, factor: float) -> torch.Tensor:
    """``blend(video, 0, factor)``."""
    return video.mul(factor).clamp_(0.0, 1.0)


def adjust_contrast(video: torch.Tensor, factor: float) -> torch.Tensor:
    """``blend(video, mean luma, factor)``."""
    # torchvision blends with the mean luma of each image (here: of each frame); the
    # luma of the channel means is the mean of the luma.
    mean = luma(video.mean(dim=(-2, -1), keepdim=True), 1.0 - factor).unsqueeze(-3)
    return torch.add(mean, video, alpha=factor).clamp_(0.0, 1.0)


def adjust_saturation(video: torch.Tensor, factor: float) -> torch.Tensor:
    """``blend(video, rgb_to_gray(video), factor)``."""
    gray = luma(video, 1.0 - factor).unsqueeze(-3)
    return torch.add(gray, video, alpha=factor).clamp_(0.0, 1.0)


def adjust_hue(video: torch.Tensor, shift: float) -> torch.Tensor:
    """Rotate the HSV hue by ``shift`` turns (an RGB -> HSV -> RGB round trip)."""
    if shift == 0.0:
        return video
    hue3, maxc, minc, chroma = _hue_max_min_chroma(video)
    # The new hue is hue3 + offset, offset = 3 + the shift in sixths in [0, 6): it lies
    # in [0, 12], and taking 6 off where it is over 6 wraps it to [0, 6] (fmod is ~3x
    # slower); _rgb_from_hue adds the offset.
    offset = 3.0 + 6.0 * (shift % 1.0)
    hue3.sub_(torch.gt(hue3, 6.0 - offset, out=torch.empty_like(hue3)), alpha=6.0)
    return _rgb_from_hue(hue3, maxc, minc, chroma, offset)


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
        height, width = video.shape[-2:]
        # Along the width, then the height: as F.pad(reflect), a (1, k) then a (k, 1) conv2d.
        return blur_matrix(w, height) @ (video @ blur_matrix(w, width).mT)


@lru_cache(maxsize=64)
def _reflect_taps(n: int, k: int, device: torch.device) -> torch.Tensor:
    """(n, k) int64: the input index under tap m of output i, ``i + m - k // 2``
    reflected into [0, n) as PyTorch's 'reflect' padding (the edge not repeated)."""
    taps = torch.arange(n).unsqueeze(1) + torch.arange(k) - k // 2
    if n == 1:
        return torch.zeros_like(taps).to(device)
    period = 2 * (n - 1)  # reflections repeat (F.pad allows only k // 2 < n)
    taps = taps.remainder(period)
    return torch.minimum(taps, period - taps).to(device)


def blur_matrix(weights: torch.Tensor, n: int) -> torch.Tensor:
    """(n, n) ``M``: ``M @ x`` filters ``x`` (length n along dim -2) with the odd-sized
    ``weights`` (tap m at offset m - k // 2), reflect padding folded in; banded."""
    k = weights.numel()
    taps = _reflect_taps(n, k, weights.device)
    matrix = torch.zeros((n, n), dtype=weights.dtype, device=weights.device)
    return matrix.scatter_add_(1, taps, weights.expand(n, k))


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
