"""Per-video augmentation: one draw per video, defaults, toggles, colour maths, and the
fast ops against plain reference implementations."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from xirl_core.config.augment import AugmentConfig
from xirl_core.data.augment import (
    JITTER_OPS,
    ColorJitter,
    GaussianBlur,
    RandomGray,
    RandomResizedCrop,
    _hue_max_min_chroma,
    _rgb_from_hue,
    adjust_hue,
    blur_kernel_size,
    blur_matrix,
    resized_crop,
    rgb_to_gray,
)
from xirl_core.pretrain.factory import build_augment


def rgb_to_hsv(video: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) RGB in [0, 1] -> HSV, hue in [0, 1) turns, from the two helpers
    ``adjust_hue`` is built of, so testing the conversions tests them."""
    hue3, maxc, _, chroma = _hue_max_min_chroma(video)
    out = torch.empty_like(video, memory_format=torch.contiguous_format)
    hue, sat, val = out.unbind(-3)
    torch.add(hue3, 3.0, out=hue).div_(6.0).remainder_(1.0)
    torch.div(chroma, maxc, out=sat).nan_to_num_(0.0)  # black: 0 / 0 -> 0
    val.copy_(maxc)
    return out


def hsv_to_rgb(video: torch.Tensor) -> torch.Tensor:
    """Inverse of ``rgb_to_hsv``."""
    h, s, v = video.unbind(-3)
    chroma = v * s
    return _rgb_from_hue(torch.mul(h, 6.0).remainder_(6.0), v, v - chroma, chroma)


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


def video(t=5, size=32, seed=0):
    return torch.rand((t, 3, size, size), generator=gen(seed))


def test_one_draw_for_all_frames_of_a_video():
    frame = video(t=1)
    clip = frame.expand(6, -1, -1, -1).contiguous()
    augment = build_augment(AugmentConfig())
    for seed in range(20):  # every op fires in some of these draws
        out = augment(clip, gen(seed))
        assert out.shape == clip.shape
        assert torch.allclose(out, out[:1].expand_as(out), atol=1e-6)
        assert 0.0 <= out.min() and out.max() <= 1.0


def test_videos_of_a_batch_get_their_own_draws_and_seeds_repeat():
    clips = video(t=3).expand(4, -1, -1, -1, -1).contiguous()
    augment = build_augment(AugmentConfig())
    out = augment.batch(clips, gen(3))
    assert out.shape == clips.shape
    assert not torch.allclose(out[0], out[1])
    assert torch.equal(out, augment.batch(clips, gen(3)))


def test_disabled_or_zero_probabilities_are_the_identity():
    clip = video()
    assert torch.equal(build_augment(AugmentConfig(enabled=False))(clip, gen()), clip)
    off = AugmentConfig.model_validate(
        {"crop": {"p": 0}, "color_jitter": {"p": 0}, "gray": {"p": 0}, "blur": {"p": 0}}
    )
    assert torch.equal(build_augment(off)(clip, gen()), clip)


def test_crop_box_follows_scale_and_ratio():
    crop = RandomResizedCrop(scale=(0.8, 1.0), ratio=(0.75, 4 / 3))
    for seed in range(50):
        top, left, h, w = crop.box(64, 64, gen(seed))
        assert 0 <= top and top + h <= 64 and 0 <= left and left + w <= 64
        assert 0.75 * 64 * 64 <= h * w <= 64 * 64 * 1.02
    assert crop(video(size=64), gen()).shape == (5, 3, 64, 64)


def test_hsv_round_trip_and_hue_rotation():
    clip = video()
    assert torch.allclose(hsv_to_rgb(rgb_to_hsv(clip)), clip, atol=1e-5)
    red = torch.zeros(1, 3, 2, 2)
    red[:, 0] = 1.0
    green = adjust_hue(red, 1 / 3)
    assert torch.allclose(green[:, 1], torch.ones(1, 2, 2), atol=1e-5)
    assert green[:, 0].abs().max() < 1e-5 and green[:, 2].abs().max() < 1e-5
    gray = torch.full((1, 3, 2, 2), 0.5)
    assert torch.allclose(adjust_hue(gray, 0.3), gray)


def test_gray_and_jitter_and_blur():
    clip = video()
    g = RandomGray(p=1.0)(clip, gen())
    assert torch.equal(g[:, 0], g[:, 1]) and torch.equal(g[:, 1], g[:, 2])
    bright = ColorJitter(brightness=0.4, contrast=0, saturation=0, hue=0, p=1.0)
    ratio = bright(torch.full((1, 3, 4, 4), 0.5), gen(1)) / 0.5
    assert 0.6 <= ratio.min() and ratio.max() <= 1.4 and torch.allclose(ratio, ratio.flatten()[0])
    flat = torch.full((2, 3, 16, 16), 0.3)
    assert torch.allclose(GaussianBlur(p=1.0)(flat, gen()), flat, atol=1e-6)
    sharp = torch.zeros(1, 3, 16, 16)
    sharp[..., 8, 8] = 1.0
    blurred = GaussianBlur(p=1.0)(sharp, gen())
    assert blurred[..., 8, 8].max() < 1.0 and blurred[..., 8, 9].min() > 0


@pytest.mark.parametrize(("size", "kernel"), [(112, 13), (224, 27), (64, 7), (32, 5), (16, 3)])
def test_blur_kernel_scales_with_the_frame(size, kernel):
    assert blur_kernel_size(size) == kernel


def test_config_ranges_are_checked():
    with pytest.raises(ValueError, match=r"crop.scale must lie in \(0, 1\]"):
        AugmentConfig.model_validate({"crop": {"scale": [0.5, 1.5]}})
    with pytest.raises(ValueError, match="blur.sigma must be an increasing pair"):
        AugmentConfig.model_validate({"blur": {"sigma": [2.0, 1.0]}})


# --- The fast ops against plain reference implementations ---------------------------
# The references are the straightforward formulations (the module's earlier code):
# F.interpolate of the crop, the where-based per-sector HSV conversions, blends with
# full tensors, F.pad(reflect) + grouped conv2d. The fast ops must match them to float
# rounding and draw the same random numbers in the same order.

ATOL = 1e-5


def ref_uniform(g, low, high):
    return low + (high - low) * float(torch.rand((), generator=g))


def ref_blend(a, b, factor):
    return (factor * a + (1.0 - factor) * b).clamp(0.0, 1.0)


def ref_gray(video):
    r, g, b = video.unbind(-3)
    return (0.299 * r + 0.587 * g + 0.114 * b).unsqueeze(-3)


def ref_brightness(video, factor):
    return ref_blend(video, torch.zeros_like(video), factor)


def ref_contrast(video, factor):
    return ref_blend(video, ref_gray(video).mean(dim=(-3, -2, -1), keepdim=True), factor)


def ref_saturation(video, factor):
    return ref_blend(video, ref_gray(video), factor)


def ref_rgb_to_hsv(video):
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


def ref_hsv_to_rgb(video):
    h, s, v = video.unbind(-3)
    h6 = h * 6.0
    sector = torch.floor(h6)
    f = h6 - sector
    sector = sector.long() % 6
    p, q, t = v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f))
    table = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)]
    out = torch.zeros_like(video)
    for k, rgb in enumerate(table):
        out = torch.where((sector == k).unsqueeze(-3), torch.stack(rgb, dim=-3), out)
    return out.clamp(0.0, 1.0)


def ref_hue(video, shift):
    if shift == 0.0:
        return video
    hsv = ref_rgb_to_hsv(video)
    hue = (hsv[..., 0:1, :, :] + shift) % 1.0
    return ref_hsv_to_rgb(torch.cat([hue, hsv[..., 1:, :, :]], dim=-3))


REF_JITTER = (ref_brightness, ref_contrast, ref_saturation, ref_hue)


def ref_resized_crop(video, top, left, h, w, size):
    crop = video[..., top : top + h, left : left + w]
    return F.interpolate(crop, size=size, mode="bilinear", align_corners=False)


def ref_blur(video, sigma, k):
    x = torch.arange(k, dtype=video.dtype) - (k - 1) / 2
    w = torch.exp(-0.5 * (x / sigma) ** 2)
    w = w / w.sum()
    flat = video.reshape(-1, 3, *video.shape[-2:])
    pad = k // 2
    flat = F.pad(flat, (pad, pad, pad, pad), mode="reflect")
    flat = F.conv2d(flat, w.view(1, 1, 1, k).expand(3, 1, 1, k), groups=3)
    flat = F.conv2d(flat, w.view(1, 1, k, 1).expand(3, 1, k, 1), groups=3)
    return flat.reshape(video.shape)


def tricky_video(t, height, width, seed=0):
    """Random frames plus the HSV corner cases: gray, black, white, tied channels,
    primaries and secondaries, a small chroma."""
    clip = torch.rand((t, 3, height, width), generator=gen(seed))
    rows = max(1, height // 8)
    clip[:, :, :rows] = clip[:, :1, :rows]  # gray
    clip[:, :, rows : 2 * rows, : width // 2] = 0.0  # black
    clip[:, :, rows : 2 * rows, width // 2 :] = 1.0  # white
    clip[:, 1, 2 * rows : 3 * rows] = clip[:, 0, 2 * rows : 3 * rows]  # r == g
    clip[:, 2, 3 * rows : 4 * rows] = clip[:, 0, 3 * rows : 4 * rows]  # r == b
    clip[:, 2, 4 * rows : 5 * rows] = clip[:, 1, 4 * rows : 5 * rows]  # g == b
    primaries = torch.tensor([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1.0]])
    clip[:, :, 5 * rows : 6 * rows] = primaries[torch.arange(width) % 6].T[:, None, :]
    near_gray = clip[:, :1, 6 * rows : 7 * rows] + 1e-3 * clip[:, :, 6 * rows : 7 * rows]
    clip[:, :, 6 * rows : 7 * rows] = near_gray.clamp(0.0, 1.0)  # small chroma
    return clip


SIZES = [(16, 16), (17, 23), (31, 31), (64, 64), (97, 61), (112, 112)]


@pytest.mark.parametrize(("height", "width"), SIZES)
def test_resized_crop_matches_interpolate(height, width):
    clip = torch.rand((3, 3, height, width), generator=gen(height * width))
    g = gen(1)
    boxes = [(0, 0, height, width), (0, 0, 1, 1), (height - 1, 0, 1, width)]
    for _ in range(8):  # random boxes of different aspects, anywhere in the frame
        h = int(torch.randint(1, height + 1, (), generator=g))
        w = int(torch.randint(1, width + 1, (), generator=g))
        top = int(torch.randint(0, height - h + 1, (), generator=g))
        left = int(torch.randint(0, width - w + 1, (), generator=g))
        boxes.append((top, left, h, w))
    for box in boxes:
        for size in [(height, width), (width, height), (112, 64)]:
            out = resized_crop(clip, *box, size)
            assert out.shape == (3, 3, *size) and out.is_contiguous()
            torch.testing.assert_close(out, ref_resized_crop(clip, *box, size), atol=ATOL, rtol=0)


@pytest.mark.parametrize(("height", "width"), SIZES)
def test_colour_ops_match_the_blends(height, width):
    clip = tricky_video(3, height, width)
    for factor in (0.0, 0.6, 0.93, 1.0, 1.07, 1.4):
        for fast, ref in zip(JITTER_OPS[:3], REF_JITTER[:3], strict=True):
            torch.testing.assert_close(fast(clip, factor), ref(clip, factor), atol=ATOL, rtol=0)
    torch.testing.assert_close(rgb_to_gray(clip), ref_gray(clip), atol=ATOL, rtol=0)


@pytest.mark.parametrize(("height", "width"), SIZES)
def test_hsv_conversions_match_the_per_sector_formulas(height, width):
    clip = tricky_video(3, height, width)
    hsv = rgb_to_hsv(clip)
    ref = ref_rgb_to_hsv(clip)
    # Hue is circular: compare the wrapped difference (a hue of -0 may round to 1).
    hue_gap = (hsv[:, 0] - ref[:, 0] + 0.5) % 1.0 - 0.5
    assert hue_gap.abs().max() <= ATOL
    torch.testing.assert_close(hsv[:, 1:], ref[:, 1:], atol=ATOL, rtol=0)
    torch.testing.assert_close(hsv_to_rgb(ref), ref_hsv_to_rgb(ref), atol=ATOL, rtol=0)
    torch.testing.assert_close(hsv_to_rgb(hsv), clip, atol=ATOL, rtol=0)
    random_hsv = torch.rand((2, 3, height, width), generator=gen(5))
    torch.testing.assert_close(
        hsv_to_rgb(random_hsv), ref_hsv_to_rgb(random_hsv), atol=ATOL, rtol=0
    )


@pytest.mark.parametrize(
    "shift", [0.0, 1e-4, 0.05, -0.05, 0.1, -0.1, 1 / 6, 1 / 3, 0.5, -0.5, 0.77]
)
def test_hue_shift_matches_the_hsv_round_trip(shift):
    for height, width in SIZES:
        clip = tricky_video(2, height, width, seed=height)
        out = adjust_hue(clip, shift)
        torch.testing.assert_close(out, ref_hue(clip, shift), atol=ATOL, rtol=0)
        assert 0.0 <= out.min() and out.max() <= 1.0


@pytest.mark.parametrize(("height", "width"), SIZES)
@pytest.mark.parametrize("kernel_at_reference", [13, 5, 100])
def test_blur_matches_reflect_pad_and_conv(height, width, kernel_at_reference):
    clip = torch.rand((2, 3, height, width), generator=gen(width))
    k = blur_kernel_size(width, kernel_at_reference)
    assert k // 2 < min(height, width)  # what F.pad's reflect allows
    blur = GaussianBlur(kernel_at_reference=kernel_at_reference, sigma=(0.5, 3.0), p=1.0)
    for seed in range(3):
        replay = gen(seed)
        torch.rand((), generator=replay)  # the coin
        sigma = ref_uniform(replay, 0.5, 3.0) * width / 112
        out = blur(clip, gen(seed))
        torch.testing.assert_close(out, ref_blur(clip, sigma, k), atol=ATOL, rtol=0)


@pytest.mark.parametrize("k", [1, 3, 7, 9])
def test_blur_matrix_folds_the_reflect_padding(k):
    weights = torch.rand(k, generator=gen(2))
    x = torch.rand((2, 5, 4), generator=gen(3))  # blurred along its length-5 dim -2
    padded = F.pad(x.unsqueeze(1), (0, 0, k // 2, k // 2), mode="reflect").squeeze(1)
    expected = sum(weights[m] * padded[:, m : m + 5] for m in range(k))
    torch.testing.assert_close(blur_matrix(weights, 5) @ x, expected, atol=ATOL, rtol=0)
    # A one-pixel axis reflects onto itself.
    one = torch.rand((2, 1, 4), generator=gen(4))
    torch.testing.assert_close(blur_matrix(weights, 1) @ one, weights.sum() * one)


def reference_augment(clip, g, jitter_p, gray_p, blur_p, fired):
    """The default ops' draws, in order, applied with the reference implementations;
    the ops that fire are added to the set ``fired``."""
    height, width = clip.shape[-2:]
    if float(torch.rand((), generator=g)) < 1.0:  # crop
        box = RandomResizedCrop(scale=(0.8, 1.0), ratio=(0.75, 1.333)).box(height, width, g)
        clip = ref_resized_crop(clip, *box, (height, width))
    if float(torch.rand((), generator=g)) < jitter_p:
        factors = [
            ref_uniform(g, 0.6, 1.4),
            ref_uniform(g, 0.6, 1.4),
            ref_uniform(g, 0.9, 1.1),
            ref_uniform(g, -0.1, 0.1),
        ]
        for op in torch.randperm(4, generator=g).tolist():
            clip = REF_JITTER[op](clip, factors[op])
        fired.add("jitter")
    if float(torch.rand((), generator=g)) < gray_p:
        clip = ref_gray(clip).expand_as(clip)
        fired.add("gray")
    if float(torch.rand((), generator=g)) < blur_p:
        fired.add("blur")
        sigma = ref_uniform(g, 1.0, 2.0) * width / 112
        clip = ref_blur(clip, sigma, blur_kernel_size(width))
    return clip


@pytest.mark.parametrize(
    ("size", "probs"),
    [(16, (0.8, 0.2, 0.2)), (33, (1.0, 0.5, 0.5)), (64, (1.0, 0.3, 0.6)), (112, (0.8, 0.2, 0.2))],
)
def test_batch_matches_the_reference_pipeline_draw_for_draw(size, probs):
    jitter_p, gray_p, blur_p = probs
    config = AugmentConfig.model_validate(
        {"color_jitter": {"p": jitter_p}, "gray": {"p": gray_p}, "blur": {"p": blur_p}}
    )
    augment = build_augment(config)
    clips = tricky_video(4 * 3, size, size).view(4, 3, 3, size, size)
    before = clips.clone()
    fired = set()
    for seed in range(4):
        g, replay = gen(seed), gen(seed)
        out = augment.batch(clips, g)
        expected = torch.stack([reference_augment(c, replay, *probs, fired) for c in clips])
        torch.testing.assert_close(out, expected, atol=ATOL, rtol=0)
        assert torch.equal(g.get_state(), replay.get_state())  # the same draws, no more
    assert fired == {"jitter", "gray", "blur"}  # every op was checked
    assert torch.equal(clips, before)  # the input frames are never written to
