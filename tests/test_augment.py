"""Per-video augmentation: one draw per video, defaults, toggles, colour maths."""

from __future__ import annotations

import pytest
import torch

from xirl_core.config.augment import AugmentConfig
from xirl_core.data.augment import (
    ColorJitter,
    GaussianBlur,
    RandomGray,
    RandomResizedCrop,
    adjust_hue,
    blur_kernel_size,
    hsv_to_rgb,
    rgb_to_hsv,
)
from xirl_core.train.factory import build_augment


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
