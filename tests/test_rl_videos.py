"""Evaluation videos of an RL run: the first ``eval_videos`` episodes of each evaluation
as videos/step_{step:07d}_ep{j}.mp4, T + 1 frames each, without changing the results."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import tiny_rl_config

from xirl_core.config.rl import RESUMABLE_FIELDS, RLConfig
from xirl_core.io import TEMP_PREFIX
from xirl_core.rl import make_rl_env, train_sac
from xirl_core.rl.evaluate import evaluate, remove_stale_videos, video_name, write_eval_video
from xirl_core.rl.train import VIDEOS_DIR
from xirl_core.run_folder import read_metrics

EPISODE = 12  # steps of an evaluation episode in these tests


def tiny(**overrides) -> RLConfig:
    """120 transitions, two evaluations (60, 120), tiny networks, 12-step episodes."""
    fields = dict(
        steps=120,
        seed_steps=80,
        max_episode_steps=EPISODE,
        eval_every=60,
        eval_episodes=3,
        eval_videos=2,
        video_size=32,
        log_every=60,
        checkpoint_every=120,
        sac={"hidden_sizes": [8, 8], "batch_size": 8},
    )
    return tiny_rl_config(**{**fields, **overrides})


def frame_count(path) -> int:
    cap = cv2.VideoCapture(str(path))
    try:
        assert cap.isOpened(), path
        return int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()


def eval_records(run) -> list[dict]:
    return [
        {k: v for k, v in r.items() if k != "wall_time"}
        for r in read_metrics(run)
        if "eval/success" in r
    ]


def test_run_writes_the_first_episodes_of_each_evaluation(tmp_path):
    run = train_sac(tiny(), tmp_path / "run")
    names = sorted(p.name for p in (run / VIDEOS_DIR).iterdir())
    assert names == [
        "step_0000060_ep0.mp4",
        "step_0000060_ep1.mp4",
        "step_0000120_ep0.mp4",
        "step_0000120_ep1.mp4",
    ]
    evals = eval_records(run)
    assert [r["eval/length"] for r in evals] == [EPISODE, EPISODE]
    for name in names:
        assert frame_count(run / VIDEOS_DIR / name) == EPISODE + 1  # reset + every step
    cap = cv2.VideoCapture(str(run / VIDEOS_DIR / names[0]))
    ok, frame = cap.read()
    cap.release()
    assert ok and frame.shape == (32, 32, 3)


def test_videos_change_no_evaluation_result(tmp_path):
    with_videos = train_sac(tiny(), tmp_path / "a")
    without = train_sac(tiny(eval_videos=0), tmp_path / "b")
    assert not (without / VIDEOS_DIR).exists()
    a, b = eval_records(with_videos), eval_records(without)
    assert [r["eval/success"] for r in a] == [r["eval/success"] for r in b]
    assert a == b


def test_rendering_leaves_the_physics_alone():
    """Same episodes, same final states, with and without recording; a policy that
    pushes around (a fixed map of the observation) so the debris move."""
    weights = np.random.default_rng(0).normal(size=(48, 2)).astype(np.float32)

    def policy(obs: np.ndarray) -> np.ndarray:
        return np.tanh(obs @ weights)

    def run(record: int):
        envs = [make_rl_env("longstick", max_episode_steps=EPISODE) for _ in range(2)]
        videos: dict[int, np.ndarray] = {}
        result = evaluate(
            policy, envs, [5, 6, 7], record=record, video_size=24, on_video=videos.__setitem__
        )
        states = [env.unwrapped.state_vector() for env in envs]
        return result, states, videos

    plain, plain_states, none = run(0)
    recorded, recorded_states, videos = run(3)
    assert plain == recorded and not none
    for s, t in zip(plain_states, recorded_states, strict=True):
        np.testing.assert_array_equal(s, t)
    assert sorted(videos) == [0, 1, 2]  # episode 2 ran in the second round
    assert all(v.shape == (EPISODE + 1, 24, 24, 3) and v.dtype == np.uint8 for v in videos.values())


def test_video_writes_are_atomic_and_stale_temps_removed(tmp_path):
    frames = np.zeros((3, 16, 16, 3), np.uint8)
    path = write_eval_video(tmp_path / "videos" / video_name(5000, 1), frames)
    assert path.name == "step_0005000_ep1.mp4" and frame_count(path) == 3
    write_eval_video(path, np.zeros((4, 16, 16, 3), np.uint8))  # replaces
    assert frame_count(path) == 4
    assert [p.name for p in path.parent.iterdir()] == [path.name]
    (path.parent / f"{TEMP_PREFIX}x.mp4-1-ab.mp4").write_bytes(b"")
    assert remove_stale_videos(path.parent) == 1
    assert [p.name for p in path.parent.iterdir()] == [path.name]
    assert remove_stale_videos(tmp_path / "none") == 0


def test_video_settings_are_resumable_and_validated():
    assert {"eval_videos", "video_size"} <= RESUMABLE_FIELDS
    assert tiny(eval_videos=0).fingerprint() == tiny(eval_videos=5, video_size=64).fingerprint()
    assert RLConfig(embodiment="longstick").eval_videos == 2
    assert RLConfig(embodiment="longstick").video_size == 128
    for bad in ({"eval_videos": -1}, {"eval_videos": 51}, {"video_size": 8}):
        with pytest.raises(ValueError):
            tiny(**bad)
