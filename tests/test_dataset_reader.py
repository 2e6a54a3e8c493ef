"""The dataset reader: our datasets, the original tools' frame folders, video files, errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from xirl_core.config import CollectConfig
from xirl_core.data import collect_dataset, list_embodiments, list_splits, list_videos
from xirl_core.data.codec import write_png, write_video
from xirl_core.errors import DatasetError


def frame(value: int, size: int = 16) -> np.ndarray:
    """A frame whose red channel encodes ``value`` and whose other channels differ."""
    img = np.zeros((size, size, 3), np.uint8)
    img[..., 0] = value
    img[..., 1] = 200
    img[..., 2] = 50
    return img


def original_layout(root: Path, n_frames: int = 12) -> Path:
    """Frames only, as the original XIRL tools write them (no .npy, no manifest)."""
    for split, emb, vid in [("train", "gripper", "0"), ("train", "gripper", "10"),
                            ("train", "gripper", "2"), ("valid", "longstick", "0")]:  # fmt: skip
        folder = root / split / emb / vid
        folder.mkdir(parents=True)
        for t in range(n_frames):
            write_png(folder / f"{t}.png", frame(10 * t))
    return root


def test_reads_a_collected_dataset_with_extras(tmp_path):
    cfg = CollectConfig(
        embodiments="longstick,gripper",
        num_demos=12,
        out=tmp_path / "ds",
        image_size=32,
        policy="random",
        max_steps=4,
    )
    collect_dataset(cfg)
    assert list_splits(cfg.out) == ["train", "valid"]
    assert list_embodiments(cfg.out, "train") == ["gripper", "longstick"]
    train = list_videos(cfg.out, "train", embodiments=["longstick"])
    ids = [int(r.video_id) for r in train]
    assert ids == sorted(ids) and len(ids) > 9  # numeric, not lexicographic (2 before 10)
    everything = list_videos(cfg.out)
    assert len(everything) == 24
    record = everything[0]
    assert record.has_states
    frames = record.load_frames()
    assert frames.shape == (5, 32, 32, 3) and frames.dtype == np.uint8
    assert record.load_states().shape == (5, 17)
    assert record.load_actions().shape == (4, 3)
    assert record.load_rewards().shape == (4,)


def test_reads_frames_only_layout_in_numeric_order(tmp_path):
    root = original_layout(tmp_path / "orig")
    records = list_videos(root, "train")
    assert [r.video_id for r in records] == ["0", "2", "10"]
    record = records[0]
    assert (record.kind, record.num_frames, record.has_states) == ("frames", 12, False)
    assert record.load_states() is None and record.load_actions() is None
    frames = record.load_frames()
    assert frames[:, 0, 0, 0].tolist() == [10 * t for t in range(12)]  # 0, 1, 2, ..., 11
    assert frames[0, 0, 0].tolist() == [0, 200, 50]  # RGB, not BGR


def test_reads_video_files_with_and_without_extras(tmp_path):
    emb_dir = tmp_path / "vids" / "train" / "shortstick"
    emb_dir.mkdir(parents=True)
    write_video(emb_dir / "0.mp4", [frame(20 * t, 32) for t in range(6)])
    write_video(emb_dir / "1.mp4", [frame(20 * t, 32) for t in range(4)])
    (emb_dir / "1").mkdir()
    np.save(emb_dir / "1" / "states.npy", np.zeros((4, 16), np.float32))
    records = list_videos(tmp_path / "vids")
    assert [(r.video_id, r.kind, r.num_frames, r.has_states) for r in records] == [
        ("0", "file", 6, False),
        ("1", "file", 4, True),
    ]
    frames = records[0].load_frames()
    assert frames.shape == (6, 32, 32, 3)
    assert abs(int(frames[0, 8, 8, 1]) - 200) < 10 and abs(int(frames[0, 8, 8, 2]) - 50) < 10
    assert records[1].load_states().shape == (4, 16)


def one_line(exc: pytest.ExceptionInfo, *needles: str) -> None:
    message = str(exc.value)
    assert "\n" not in message
    for needle in needles:
        assert needle in message


def test_missing_root(tmp_path):
    with pytest.raises(DatasetError) as info:
        list_videos(tmp_path / "nope")
    one_line(info, "not found", str(tmp_path / "nope"))


def test_missing_split(tmp_path):
    root = original_layout(tmp_path / "orig")
    with pytest.raises(DatasetError) as info:
        list_videos(root, "test")
    one_line(info, "'test'", "has: train, valid", str(root))
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError) as info:
        list_videos(tmp_path / "empty")
    one_line(info, "no train/ or valid/", str(tmp_path / "empty"))


def test_unknown_embodiment(tmp_path):
    root = original_layout(tmp_path / "orig")
    with pytest.raises(DatasetError) as info:
        list_videos(root, "train", embodiments=["longstick"])
    one_line(info, "'longstick'", "has: gripper")


def test_empty_video(tmp_path):
    root = original_layout(tmp_path / "orig")
    (root / "train" / "gripper" / "7").mkdir()
    with pytest.raises(DatasetError) as info:
        list_videos(root)
    one_line(info, "no frames", str(root / "train" / "gripper" / "7"))


def test_corrupt_image(tmp_path):
    root = original_layout(tmp_path / "orig")
    bad = root / "train" / "gripper" / "2" / "3.png"
    bad.write_bytes(b"not a png")
    record = [r for r in list_videos(root, "train") if r.video_id == "2"][0]
    with pytest.raises(DatasetError) as info:
        record.load_frames()
    one_line(info, "cannot read image", str(bad))


def test_corrupt_video_and_wrong_extras(tmp_path):
    emb_dir = tmp_path / "vids" / "train" / "gripper"
    emb_dir.mkdir(parents=True)
    (emb_dir / "0.mp4").write_bytes(b"\x00" * 64)
    with pytest.raises(DatasetError) as info:
        list_videos(tmp_path / "vids")
    one_line(info, str(emb_dir / "0.mp4"))
    (emb_dir / "0.mp4").unlink()
    root = original_layout(tmp_path / "orig")
    np.save(root / "train" / "gripper" / "0" / "states.npy", np.zeros((3, 16), np.float32))
    with pytest.raises(DatasetError) as info:
        list_videos(root, "train")[0].load_states()
    one_line(info, "states.npy", "expected 12 rows")


def test_hidden_and_temporary_entries_are_ignored(tmp_path):
    root = original_layout(tmp_path / "orig")
    (root / "train" / "gripper" / ".tmp-5-1-ab").mkdir()
    (root / "train" / "gripper" / ".DS_Store").write_bytes(b"")
    assert [r.video_id for r in list_videos(root, "train")] == ["0", "2", "10"]
    assert cv2.imread(str(root / "train" / "gripper" / "0" / "0.png")) is not None
