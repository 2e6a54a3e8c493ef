"""xirl collect's pipeline: layout, contents, manifest, seeding, determinism, resuming."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

import xirl_core.data.collect as collect_mod
import xmagical
from xirl_core.config import CollectConfig
from xirl_core.data import collect_dataset, list_videos
from xirl_core.data.rollout import make_collect_env
from xirl_core.data.seeding import attempt_seeds, embodiment_index, split_of
from xirl_core.errors import CollectError
from xirl_core.io import TEMP_PREFIX
from xmagical.experts import Policy


def tiny(out: Path, **overrides) -> CollectConfig:
    """Random policy, few short episodes, small frames: the mechanics, fast."""
    base = dict(
        embodiments=["longstick", "gripper"],
        num_demos=4,
        out=out,
        image_size=32,
        policy="random",
        max_steps=6,
        valid_fraction=0.25,
    )
    return CollectConfig(**{**base, **overrides})


def tree(root: Path) -> dict[str, bytes]:
    """Relative path -> bytes of every file under root (the lock file excluded)."""
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != collect_mod.LOCK_NAME
    }


class TeleportPolicy(Policy):
    """A stand-in expert, independent of the real one: in the attempts its generator
    picks, it puts the debris into the goal, so the episode is solved after one step."""

    def __init__(self, embodiment: str, noise: float, p_success: float = 0.5) -> None:
        self.p_success = p_success

    def reset(self, env, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self.solve = rng.random() < self.p_success

    def act(self, env) -> np.ndarray:
        if self.solve:
            for i, debris in enumerate(env.debris):
                debris.body.position = (-0.5 + 0.5 * i, 0.96)
                debris.body.velocity = (0.0, 0.0)
        return np.zeros(env.action_dim, np.float32)


def use_policy(monkeypatch, factory) -> None:
    monkeypatch.setattr(collect_mod, "make_policy", lambda name, emb, noise: factory(emb, noise))


# -- layout and contents ---------------------------------------------------------------
def test_png_layout_frames_and_arrays(tmp_path):
    cfg = tiny(tmp_path / "ds")
    collect_dataset(cfg)
    for emb in cfg.embodiments:
        for i in range(cfg.num_demos):
            split = split_of(cfg.seed, i, cfg.valid_fraction)
            demo = cfg.out / split / emb / str(i)
            states = np.load(demo / "states.npy")
            actions = np.load(demo / "actions.npy")
            rewards = np.load(demo / "rewards.npy")
            info = json.loads((demo / "demo.json").read_text())
            t = info["length"]
            pngs = sorted(int(p.stem) for p in demo.glob("*.png"))
            assert pngs == list(range(t + 1))
            assert states.shape == (t + 1, 16 + (emb == "gripper")) and states.dtype == np.float32
            assert actions.shape == (t, 2 + (emb == "gripper")) and actions.dtype == np.float32
            assert rewards.shape == (t,) and rewards.dtype == np.float32
            assert info == {
                "embodiment": emb,
                "index": i,
                "split": split,
                "attempts": 1,
                "length": t,
                "num_frames": t + 1,
                "solved": info["solved"],
            }


@pytest.mark.parametrize("view", ["allo", "ego"])
def test_png_frames_are_the_env_render_in_rgb(tmp_path, view):
    cfg = tiny(
        tmp_path / "ds", embodiments=["longstick"], num_demos=1, variant="TestColor", view=view
    )
    collect_dataset(cfg)
    env = make_collect_env("longstick", view, "TestColor", 6, 32)
    env.reset(seed=attempt_seeds(cfg.seed, "longstick", 0, 0).env_seed)
    expected = env.unwrapped.render_view(view, resolution=32)
    split = split_of(cfg.seed, 0, cfg.valid_fraction)
    bgr = cv2.imread(str(cfg.out / split / "longstick" / "0" / "0.png"))
    np.testing.assert_array_equal(bgr[..., ::-1], expected)


def test_manifest_fields(tmp_path):
    cfg = tiny(tmp_path / "ds", num_demos=8)
    summary = collect_dataset(cfg)
    manifest = json.loads((cfg.out / "dataset.json").read_text())
    assert manifest == summary.manifest
    assert manifest["xirl_version"]
    assert manifest["settings"] == {
        "valid_fraction": 0.25,
        "seed": 0,
        "image_size": 32,
        "view": "allo",
        "variant": "TestLayout",
        "policy": "random",
        "noise": 0.1,
        "max_steps": 6,
        "max_attempts": 20,
        "format": "png",
        "physics": 2,
    }
    assert "T + 1 frames" in manifest["length_unit"]
    for emb in cfg.embodiments:
        entry = manifest["embodiments"][emb]
        assert entry["train"]["demos"] == 6 and entry["valid"]["demos"] == 2
        total = entry["total"]
        assert total["demos"] == total["attempts"] == 8 and total["discarded"] == 0
        assert total["steps_mean"] == 6.0 and total["steps_std"] == 0.0
        assert total["frames_mean"] == 7.0


def test_random_policy_keeps_failures(tmp_path):
    cfg = tiny(tmp_path / "ds", max_steps=5)
    summary = collect_dataset(cfg)
    records = list_videos(cfg.out)
    assert len(records) == 8
    for record in records:
        assert record.num_frames == 6
        assert record.load_rewards().max() < 1.0
    assert summary.stats("gripper")["solved"] == 0


# -- the success filter ------------------------------------------------------------------
def test_scripted_demos_are_solved_and_end_with_reward_one(tmp_path):
    cfg = tiny(
        tmp_path / "ds",
        embodiments=["longstick"],
        num_demos=2,
        policy="scripted",
        noise=0.0,
        max_steps=60,
        max_attempts=2,
    )
    summary = collect_dataset(cfg)
    stats = summary.stats("longstick")
    assert stats["demos"] + stats["failed"] == 2
    for record in list_videos(cfg.out):
        rewards = record.load_rewards()
        assert rewards[-1] == 1.0 and (rewards[:-1] < 1.0).all()


def test_only_solved_attempts_kept_and_discards_counted(tmp_path, monkeypatch):
    use_policy(monkeypatch, lambda emb, noise: TeleportPolicy(emb, noise, p_success=0.4))
    cfg = tiny(tmp_path / "ds", policy="scripted", num_demos=6, max_attempts=3)
    events = []
    summary = collect_dataset(cfg, on_event=events.append)
    assert len(events) == 12
    for emb in cfg.embodiments:
        stats = summary.stats(emb)
        kept = [e for e in events if e.embodiment == emb and e.status == "kept"]
        failed = [e for e in events if e.embodiment == emb and e.status == "failed"]
        assert stats["demos"] == len(kept) and stats["failed"] == len(failed)
        assert stats["attempts"] == sum(e.attempts for e in kept + failed)
        assert stats["discarded"] == stats["attempts"] - stats["demos"]
        assert all(e.attempts == 3 for e in failed)
        for e in failed:
            assert (cfg.out / "failed" / emb / f"{e.index}.json").is_file()
    assert any(e.attempts > 1 for e in events if e.status == "kept")
    for record in list_videos(cfg.out):
        assert record.load_rewards()[-1] == 1.0
        assert record.num_frames == 2  # solved by the first step


def test_failed_demos_are_not_retried_on_resume(tmp_path, monkeypatch):
    use_policy(monkeypatch, lambda emb, noise: TeleportPolicy(emb, noise, p_success=0.0))
    cfg = tiny(tmp_path / "ds", policy="scripted", num_demos=2, max_attempts=2)
    collect_dataset(cfg)

    def no_rollouts(emb, noise):
        raise AssertionError("a settled demo was generated again")

    use_policy(monkeypatch, no_rollouts)
    events = []
    summary = collect_dataset(cfg, on_event=events.append)
    assert [e.status for e in events] == ["failed"] * 4 and all(e.from_disk for e in events)
    assert summary.stats("longstick")["failed"] == 2


# -- seeding, splits, determinism --------------------------------------------------------
def test_seeds_depend_on_every_coordinate():
    base = attempt_seeds(0, "longstick", 3, 1).env_seed
    assert base == attempt_seeds(0, "longstick", 3, 1).env_seed
    others = [
        attempt_seeds(1, "longstick", 3, 1),
        attempt_seeds(0, "gripper", 3, 1),
        attempt_seeds(0, "longstick", 4, 1),
        attempt_seeds(0, "longstick", 3, 0),
    ]
    assert len({base, *(s.env_seed for s in others)}) == 5
    assert [embodiment_index(e) for e in xmagical.EMBODIMENT_NAMES] == [0, 1, 2, 3]


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.25, 0.5])
def test_split_is_a_stable_exact_share(fraction):
    splits = [split_of(7, i, fraction) for i in range(200)]
    for n in (10, 50, 200):
        assert abs(splits[:n].count("valid") - n * fraction) <= 1
    assert splits != [split_of(8, i, fraction) for i in range(200)] or fraction == 0.0


def test_one_and_two_workers_write_identical_files(tmp_path):
    one = tiny(tmp_path / "one", num_demos=3)
    two = tiny(tmp_path / "two", num_demos=3, workers=2)
    collect_dataset(one)
    collect_dataset(two)
    assert tree(one.out) == tree(two.out)


# -- resuming and extending --------------------------------------------------------------
def test_resume_completes_missing_demos_and_leaves_complete_ones(tmp_path):
    cfg = tiny(tmp_path / "ds")
    collect_dataset(cfg)
    reference = tree(cfg.out)
    split = split_of(cfg.seed, 2, cfg.valid_fraction)
    missing = cfg.out / split / "gripper" / "2"
    stale = cfg.out / split / "gripper" / f"{TEMP_PREFIX}2-123-abcd"
    kept = {p: p.stat().st_mtime_ns for p in cfg.out.rglob("*.png") if missing not in p.parents}
    missing.rename(stale)  # a half-written demo of a crashed run: a temp folder, no demo
    (stale / "5.png").write_bytes(b"truncated")

    events = []
    summary = collect_dataset(cfg, on_event=events.append)
    assert tree(cfg.out) == reference
    assert not stale.exists() and summary.stale_removed == 1
    assert {p: p.stat().st_mtime_ns for p in kept} == kept
    assert [(e.embodiment, e.index) for e in events if not e.from_disk] == [("gripper", 2)]


def test_interrupted_run_resumes_to_the_same_dataset(tmp_path):
    whole = tiny(tmp_path / "whole")
    collect_dataset(whole)
    cut = tiny(tmp_path / "cut")
    seen = []

    def interrupt(event):
        seen.append(event)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        collect_dataset(cut, on_event=interrupt)
    assert (cut.out / "dataset.json").is_file()
    collect_dataset(cut)
    assert tree(cut.out) == tree(whole.out)


def test_more_demos_extend_without_touching_existing_ones(tmp_path):
    small = tiny(tmp_path / "ds", num_demos=3)
    collect_dataset(small)
    before = tree(small.out)
    stamps = {p: p.stat().st_mtime_ns for p in small.out.rglob("*.npy")}
    big = tiny(tmp_path / "ds", num_demos=6)
    summary = collect_dataset(big)
    after = tree(big.out)
    assert {k: v for k, v in after.items() if k in before and k != "dataset.json"} == {
        k: v for k, v in before.items() if k != "dataset.json"
    }
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert summary.stats("longstick")["demos"] == 6
    collect_dataset(tiny(tmp_path / "direct", num_demos=6))
    assert tree(tmp_path / "direct") == after


def test_other_embodiments_can_be_added(tmp_path):
    collect_dataset(tiny(tmp_path / "ds", embodiments=["longstick"], num_demos=2))
    summary = collect_dataset(tiny(tmp_path / "ds", embodiments=["gripper"], num_demos=2))
    assert set(summary.manifest["embodiments"]) == {"gripper", "longstick"}


# -- refusals and overwrite --------------------------------------------------------------
def test_settings_mismatch_is_refused_then_overwrite_replaces(tmp_path):
    collect_dataset(tiny(tmp_path / "ds", num_demos=2))
    with pytest.raises(CollectError) as info:
        collect_dataset(tiny(tmp_path / "ds", num_demos=2, image_size=40, noise=0.0))
    message = str(info.value)
    assert "image_size: 32 -> 40" in message and "noise: 0.1 -> 0.0" in message
    assert "\n" not in message
    summary = collect_dataset(tiny(tmp_path / "ds", num_demos=1, image_size=40, overwrite=True))
    assert summary.manifest["settings"]["image_size"] == 40
    assert [r.num_frames for r in list_videos(tmp_path / "ds")] == [7, 7]
    assert cv2.imread(str(list_videos(tmp_path / "ds")[0].frame_files[0])).shape == (40, 40, 3)


def test_folder_with_foreign_demos_is_refused(tmp_path):
    (tmp_path / "ds" / "train" / "longstick" / "0").mkdir(parents=True)
    with pytest.raises(CollectError, match="no dataset.json"):
        collect_dataset(tiny(tmp_path / "ds"))


def test_unwritable_output_is_refused(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(CollectError, match="file"):
        collect_dataset(tiny(tmp_path / "file" / "ds"))


# -- mp4 ---------------------------------------------------------------------------------
def test_mp4_format_writes_and_reads_back(tmp_path):
    small = dict(embodiments=["longstick"], num_demos=2, image_size=48)
    png = tiny(tmp_path / "png", **small)
    mp4 = tiny(tmp_path / "mp4", **small, format="mp4")
    collect_dataset(png)
    collect_dataset(mp4)
    for i in range(2):
        split = split_of(0, i, mp4.valid_fraction)
        assert (mp4.out / split / "longstick" / f"{i}.mp4").is_file()
        extras = mp4.out / split / "longstick" / str(i)
        assert sorted(p.name for p in extras.iterdir()) == [
            "actions.npy",
            "demo.json",
            "rewards.npy",
            "states.npy",
        ]
    for a, b in zip(list_videos(png.out), list_videos(mp4.out), strict=True):
        assert b.kind == "file" and b.num_frames == a.num_frames == 7
        np.testing.assert_array_equal(a.load_states(), b.load_states())
        frames_png, frames_mp4 = a.load_frames(), b.load_frames()
        assert frames_mp4.shape == frames_png.shape and frames_mp4.dtype == np.uint8
        # Lossy codec: close on average, and the channels are not swapped.
        diff = np.abs(frames_mp4.astype(int) - frames_png.astype(int)).mean()
        assert diff < 12
        swapped = np.abs(frames_mp4[..., ::-1].astype(int) - frames_png.astype(int)).mean()
        assert diff < swapped


# -- config ------------------------------------------------------------------------------
def test_config_yaml_round_trip(tmp_path):
    cfg = tiny(tmp_path / "ds", embodiments="Gripper, longstick", view="ego", format="mp4")
    assert cfg.embodiments == ["gripper", "longstick"]
    assert CollectConfig.from_yaml(cfg.to_yaml()) == cfg
    cfg.save_yaml(tmp_path / "c.yaml")
    assert CollectConfig.load_yaml(tmp_path / "c.yaml") == cfg
    assert CollectConfig().embodiments == list(xmagical.EMBODIMENT_NAMES)


@pytest.mark.parametrize(
    ("key", "value", "allowed"),
    [
        ("embodiments", "gripper,wheel", "known: gripper, shortstick"),
        ("num_demos", 0, "greater than or equal to 1"),
        ("valid_fraction", 1.0, "less than 1"),
        ("variant", "TestWind", "known: Demo, TestLayout"),
        ("view", "top", "'allo' or 'ego'"),
        ("policy", "oracle", "known: scripted, random"),
        ("format", "gif", "'png' or 'mp4'"),
        ("image_size", 8, "greater than or equal to 16"),
    ],
)
def test_validation_errors_name_key_value_and_allowed(key, value, allowed):
    with pytest.raises(ValidationError) as info:
        CollectConfig(**{key: value})
    text = str(info.value)
    assert key in text and str(value) in text and allowed in text


def test_unknown_config_key_is_refused():
    with pytest.raises(ValidationError, match="num_demo"):
        CollectConfig.from_yaml("num_demo: 3\n")


def test_a_dataset_of_another_physics_is_not_extended(tmp_path):
    """Demos made on an earlier physics model must not be mixed with new ones."""
    cfg = tiny(tmp_path / "ds", num_demos=2)
    collect_dataset(cfg)
    path = cfg.out / "dataset.json"
    manifest = json.loads(path.read_text())
    manifest["settings"]["physics"] = 1
    path.write_text(json.dumps(manifest))
    with pytest.raises(CollectError, match="physics: 1 -> 2"):
        collect_dataset(tiny(tmp_path / "ds", num_demos=4))


def test_after_solved_records_the_robot_stepping_back_with_the_task_still_done(tmp_path):
    base = dict(
        embodiments=["gripper", "mediumstick"], num_demos=3, policy="scripted", max_steps=300
    )
    plain = collect_dataset(tiny(tmp_path / "plain", **base))
    more = collect_dataset(tiny(tmp_path / "more", **base, after_solved=30))
    for emb in ("gripper", "mediumstick"):
        assert more.stats(emb)["steps_mean"] > plain.stats(emb)["steps_mean"] + 3
    moved = 0
    for record in list_videos(tmp_path / "more"):
        rewards, states = record.load_rewards(), record.load_states()
        done = int(np.argmax(rewards == 1.0))
        assert (rewards[done:] == 1.0).all() and (rewards[:done] < 1.0).all()
        assert len(states) == len(rewards) + 1
        if len(rewards) - done > 20:  # the robot moved away from where it finished
            moved += 1
            assert np.linalg.norm(states[-1, :2] - states[done + 1, :2]) > 0.1
    assert moved >= 2
    # Off (0) leaves the settings and sweep IDs of datasets made before the setting.
    settings = json.loads((tmp_path / "plain" / "dataset.json").read_text())["settings"]
    assert "after_solved" not in settings
    assert "after_solved" not in tiny(tmp_path / "x").fingerprint()
    assert tiny(tmp_path / "x", after_solved=5).fingerprint()["after_solved"] == 5
