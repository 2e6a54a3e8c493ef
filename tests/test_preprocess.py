"""preprocess_frames: the one uint8 -> encoder-input path (shape, range, resize, errors)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from xirl_core.errors import FramesError, XirlError
from xirl_core.preprocess import frames_to_tensor, preprocess_frames, resize_frames


def random_frames(n=3, h=40, w=40, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (n, h, w, 3), dtype=np.uint8)


def test_shape_dtype_range_and_channel_order():
    frames = random_frames(h=50, w=70)
    out = preprocess_frames(frames, 32)
    assert out.shape == (3, 3, 32, 32) and out.dtype == torch.float32
    assert 0.0 <= out.min() and out.max() <= 1.0
    red = np.zeros((1, 8, 8, 3), np.uint8)
    red[..., 0] = 255
    assert torch.equal(preprocess_frames(red, 8)[0, 0], torch.ones(8, 8))  # channel 0 = R
    assert preprocess_frames(red, 8)[0, 1:].abs().max() == 0


def test_downscaling_is_area_interpolation_and_same_size_is_exact():
    frames = random_frames(n=2, h=64, w=64)
    expected = np.stack([cv2.resize(f, (16, 16), interpolation=cv2.INTER_AREA) for f in frames])
    assert np.array_equal(resize_frames(frames, 16), expected)
    out = preprocess_frames(frames, 64)
    assert torch.equal(out, torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255)


def test_upscaling_works_and_no_imagenet_normalisation():
    frames = np.full((1, 10, 10, 3), 128, np.uint8)
    out = preprocess_frames(frames, 32)
    assert out.shape == (1, 3, 32, 32)
    assert torch.allclose(out, torch.full_like(out, 128 / 255))


def test_frames_to_tensor_keeps_leading_axes():
    frames = random_frames(n=6).reshape(2, 3, 40, 40, 3)
    assert frames_to_tensor(frames).shape == (2, 3, 3, 40, 40)


@pytest.mark.parametrize(
    ("frames", "message"),
    [
        (
            np.zeros((2, 8, 8, 3), np.float32),
            "expected uint8 RGB frames of shape (N, H, W, 3), got float32",
        ),
        (np.zeros((8, 8, 3), np.uint8), "add a batch axis"),
        (np.zeros((2, 8, 8), np.uint8), "got uint8 (2, 8, 8)"),
        ([[0]], "expected frames as a numpy array, got list"),
    ],
)
def test_bad_input_names_expected_and_got(frames, message):
    with pytest.raises(FramesError, match=None) as info:
        preprocess_frames(frames, 8)
    assert message in str(info.value)
    assert isinstance(info.value, XirlError)
