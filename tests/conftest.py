"""Shared fixtures: a tiny hand-made video dataset in the collect layout.

Each video shows a square moving from the left edge to the right one (its colour
depends on the embodiment), so frame order is learnable and the first and last frames
differ; lengths vary so the samplers meet short videos. Written with the dataset
codec, as ``xirl collect`` writes PNG demos, with ``rewards.npy`` and ``states.npy``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from xirl_core.config.rl import RLConfig
from xirl_core.data import codec

COLOURS = {"longstick": (220, 40, 40), "gripper": (40, 200, 60), "shortstick": (40, 60, 220)}

# The settings that make `xirl pretrain` fast enough for a test, whatever the preset.
TINY_PRETRAIN = [
    "data.frames_per_video=4",
    "data.videos_per_batch=2",
    "data.load_workers=1",
    "train.eval_every=2",
    "train.log_every=1",
    "train.eval_batches=1",
    "train.num_threads=1",
]


TINY_GRID = Path(__file__).resolve().parent / "grids" / "tiny.yaml"


def long_pretraining_grid(tmp_path: Path) -> Path:
    """The tiny grid, one TCC encoder that would train for hours."""
    grid = yaml.safe_load(TINY_GRID.read_text())
    grid["axes"]["algorithms"] = ["tcc"]
    grid["axes"]["seeds"] = [0]
    grid["stages"]["pretrain"]["set"] = [
        s for s in grid["stages"]["pretrain"]["set"] if not s.startswith("train.max_iters")
    ] + ["train.max_iters=1000000"]
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(grid))
    return path


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead and not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    if not Path("/proc").is_dir():  # no process table to ask: it answered the signal
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:  # exited meanwhile
        return False
    return state != "Z"


def children_of(pid: int) -> list[int]:
    """The pids of ``pid``'s child processes (Linux: the parent field of /proc/*/stat)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()  # after "pid (name)"
        except OSError:  # exited meanwhile
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def wait_for(predicate, seconds: float) -> bool:
    """Poll ``predicate`` until it holds (True) or ``seconds`` pass (False)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def tiny_rl_config(**overrides) -> RLConfig:
    """An RL run small enough for a test: ~300 transitions of longstick on 4 envs, tiny
    networks, 25-step episodes (several ends per env); ``overrides`` replace fields."""
    fields = dict(
        embodiment="longstick",
        steps=300,
        seed_steps=100,
        num_envs=4,
        max_episode_steps=25,
        eval_every=200,
        eval_episodes=2,
        log_every=100,
        checkpoint_every=200,
        device="cpu",
        sac={"hidden_sizes": [16, 16], "batch_size": 16},
    )
    fields.update(overrides)
    return RLConfig(**fields)


def tiny_pretrain_args(image_size: int, *extra: str) -> list[str]:
    """``--set`` options of TINY_PRETRAIN, at ``image_size``, plus ``extra`` settings."""
    settings = [f"data.image_size={image_size}", *TINY_PRETRAIN, *extra]
    return [arg for setting in settings for arg in ("--set", setting)]


def moving_square(num_frames: int, size: int, colour: tuple[int, int, int]) -> np.ndarray:
    frames = np.full((num_frames, size, size, 3), 30, dtype=np.uint8)
    side = max(2, size // 4)
    for t in range(num_frames):
        x = round(t * (size - side) / max(num_frames - 1, 1))
        frames[t, size // 2 - side // 2 : size // 2 + side // 2, x : x + side] = colour
    return frames


def write_video(folder: Path, frames: np.ndarray) -> None:
    folder.mkdir(parents=True)
    for t, frame in enumerate(frames):
        codec.write_png(folder / f"{t}.png", frame)
    steps = len(frames) - 1
    np.save(folder / "rewards.npy", np.linspace(0, 1, steps, dtype=np.float32))
    np.save(folder / "states.npy", np.arange(len(frames) * 4, dtype=np.float32).reshape(-1, 4))


def make_dataset(
    root: Path,
    embodiments: tuple[str, ...] = ("longstick", "gripper"),
    train: int = 4,
    valid: int = 2,
    size: int = 24,
    lengths: tuple[int, ...] = (9, 12, 14, 11, 10, 13),
) -> Path:
    for e in embodiments:
        for i in range(train + valid):
            split = "train" if i < train else "valid"
            n = lengths[i % len(lengths)]
            write_video(root / split / e / str(i), moving_square(n, size, COLOURS[e]))
    return root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """Two embodiments, 4 train + 2 valid videos each, 9-14 frames of 24 px."""
    return make_dataset(tmp_path_factory.mktemp("tiny") / "data")


@pytest.fixture
def one_thread():
    """One torch thread: tiny models run fastest so, and on a shared 2-core machine two
    threads stall (~10x slower) when another process holds a core."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def xmagical_goal_run(tmp_path_factory) -> Path:
    """A pretraining run with an embedded goal on a tiny X-MAGICAL dataset (random-policy
    demos of longstick and gripper, 32 px; gripper held out): what the scene check needs."""
    from typer.testing import CliRunner

    from xirl_cli.main import app
    from xirl_core.config.pretrain import PretrainConfig
    from xirl_core.pretrain import pretrain

    folder = tmp_path_factory.mktemp("xmagical-run")
    data = folder / "ds"
    collect = [
        "collect", "--embodiments", "longstick,gripper", "--out", str(data),
        "--image-size", "32", "--policy", "random", "--max-steps", "6", "--num-demos", "4",
        "--valid-fraction", "0.25",
    ]  # fmt: skip
    assert CliRunner().invoke(app, collect).exit_code == 0
    config = {
        "data": {"root": str(data), "image_size": 16, "frames_per_video": 6,
                 "videos_per_batch": 3, "load_workers": 1, "holdout": "gripper"},
        "model": {"width": 4, "depth": 2, "embedding_dim": 8},
        "train": {"max_iters": 2, "log_every": 1, "eval_every": 2, "checkpoint_every": 2,
                  "eval_batches": 1, "device": "cpu", "num_threads": 1},
    }  # fmt: skip
    run = pretrain(PretrainConfig.model_validate(config), folder / "run")
    assert CliRunner().invoke(app, ["embed-goal", str(run)]).exit_code == 0
    return run


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first: under ``pytest -n`` (scripts/test.sh) the longest ones then
    start at once, each on a worker of its own, and the quick ones fill the other
    workers around them, instead of one long test starting last and running alone."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
