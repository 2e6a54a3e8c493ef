"""FrameCache: decode once, resize with the shared helper, persist keyed by size."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import make_dataset

import xirl_core.data.dataset as dataset_mod
from xirl_core.data import codec, list_videos
from xirl_core.data.frame_cache import FrameCache, cache_key
from xirl_core.errors import DatasetError
from xirl_core.preprocess import preprocess_frames, resize_frames


def test_frames_match_preprocess_and_extras_are_kept(tiny_dataset):
    cache = FrameCache.load(tiny_dataset, "train", None, 16)
    records = list_videos(tiny_dataset, "train")
    assert len(cache) == len(records) == 8
    assert cache.embodiments == ("gripper", "longstick")
    for video, record in zip(cache.videos, records, strict=True):
        raw = record.load_frames()
        assert video.frames.dtype == np.uint8 and video.frames.shape == (len(raw), 16, 16, 3)
        assert np.array_equal(video.frames, resize_frames(raw, 16))
        # the training path (cache, then to float) is the evaluation path exactly
        as_float = video.frames.transpose(0, 3, 1, 2) / np.float32(255)
        assert np.array_equal(as_float, preprocess_frames(raw, 16).numpy())
        assert video.num_frames == len(raw) and video.length == len(raw) - 1
        assert video.embodiment == record.embodiment and video.video_id == record.video_id
        assert video.rewards.shape == (len(raw) - 1,)
        assert video.states.shape == (len(raw), 4)
    assert list(cache.num_frames) == [r.num_frames for r in records]


def test_only_the_asked_embodiments(tiny_dataset):
    cache = FrameCache.load(tiny_dataset, "valid", ["longstick"], 16, workers=2)
    assert {v.embodiment for v in cache.videos} == {"longstick"} and len(cache) == 2
    with pytest.raises(DatasetError, match="embodiment 'mediumstick' not found"):
        FrameCache.load(tiny_dataset, "valid", ["mediumstick"], 16)


def test_persisted_cache_skips_decoding_and_is_keyed_by_size(tiny_dataset, tmp_path, monkeypatch):
    first = FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=tmp_path)
    folder = tmp_path / cache_key(tiny_dataset, 16)
    files = sorted(folder.rglob("*.npy"))
    assert len(files) == 4 and folder.name.startswith("16px-")
    assert not any(p.name.startswith(".tmp-") for p in folder.rglob("*"))

    def no_decoding(record):
        raise AssertionError("decoded a video that the cache holds")

    monkeypatch.setattr(dataset_mod, "load_frames", no_decoding)
    again = FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=tmp_path)
    for a, b in zip(first.videos, again.videos, strict=True):
        assert np.array_equal(a.frames, b.frames)
    monkeypatch.undo()
    other = FrameCache.load(tiny_dataset, "train", ["gripper"], 20, cache_dir=tmp_path)
    assert other[0].frames.shape[1:] == (20, 20, 3)
    assert (tmp_path / cache_key(tiny_dataset, 20)).is_dir()


def test_stale_cache_file_is_redone(tiny_dataset, tmp_path):
    FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=tmp_path)
    (path,) = (tmp_path / cache_key(tiny_dataset, 16) / "train" / "gripper").glob("0-*.npy")
    np.save(path, np.zeros((2, 16, 16, 3), np.uint8))  # wrong frame count
    cache = FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=tmp_path)
    assert cache[0].num_frames == list_videos(tiny_dataset, "train", ["gripper"])[0].num_frames
    path.write_bytes(b"not an npy file")
    assert (
        FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=tmp_path)[0].num_frames
        > 2
    )


def test_a_video_changed_in_place_is_decoded_again(tmp_path):
    root = make_dataset(tmp_path / "data", embodiments=("gripper",), train=2, valid=0)
    cache_dir = tmp_path / "cache"
    before = FrameCache.load(root, "train", None, 16, cache_dir=cache_dir)
    frame = root / "train" / "gripper" / "0" / "0.png"
    codec.write_png(frame, np.full((24, 24, 3), 255, np.uint8))  # an edited first frame
    os.utime(frame, ns=(frame.stat().st_atime_ns, frame.stat().st_mtime_ns + 10**9))
    after = FrameCache.load(root, "train", None, 16, cache_dir=cache_dir)
    assert (after[0].frames[0] == 255).all() and not (before[0].frames[0] == 255).all()
    assert np.array_equal(after[1].frames, before[1].frames)
    # the stale file of the old source is gone: one cached file per video
    assert len(list((cache_dir / cache_key(root, 16) / "train" / "gripper").glob("0-*.npy"))) == 1


def test_an_unwritable_cache_folder_falls_back_to_memory(tiny_dataset, tmp_path):
    blocked = tmp_path / "file-not-folder"
    blocked.write_text("a file where the cache folder should be")
    cache = FrameCache.load(tiny_dataset, "train", ["gripper"], 16, cache_dir=blocked)
    assert len(cache) == 4 and cache[0].frames.shape[1:] == (16, 16, 3)
