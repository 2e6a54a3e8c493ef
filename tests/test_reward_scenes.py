"""The hand-placed scene check: which scenes each body gets, and that the finish margin
tells a reward that pays for finishing from one that pays for parking."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

import xmagical
from xirl_cli.main import app
from xirl_core.evaluation.scenes import FINISHED, UNFINISHED, check_scenes, render_scenes
from xmagical import palette

SIZE = 64
GOAL_ROWS = int((1.122 - 0.76) / 2.244 * SIZE)  # image rows above the goal zone's bottom


class PixelReward:
    """A stand-in reward read off the picture: the share of ``colour`` in the goal band."""

    render_size = SIZE

    def __init__(self, colour) -> None:
        self.colour = np.array(colour)

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        band = frames[:, :GOAL_ROWS]
        return np.all(band == self.colour, axis=-1).mean(axis=(1, 2)) - 1.0


class BlocksInReward(PixelReward):
    """Pays for the blocks seen in the goal band (one blob of red each), whatever the
    robot covers of them: a reward whose optimum is the task."""

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        mask = np.all(frames[:, :GOAL_ROWS] == self.colour, axis=-1).astype(np.uint8)
        return np.array([cv2.connectedComponents(m)[0] - 1 for m in mask]) / 3.0 - 1.0


@pytest.mark.parametrize("embodiment", xmagical.EMBODIMENT_NAMES)
def test_every_body_gets_finished_and_unfinished_scenes(embodiment):
    scenes = render_scenes(embodiment, SIZE)
    names = [s["name"] for s in scenes]
    assert len(names) == len(set(names))
    assert {s["blocks_in"] for s in scenes if s["finished"]} == {3}
    assert {s["blocks_in"] for s in scenes if not s["finished"]} == {0, 1, 2}
    assert all(s["frame"].shape == (SIZE, SIZE, 3) for s in scenes)
    for scene in scenes:  # each comes with its mirror image
        if not scene["name"].endswith("(mirrored)"):
            assert f"{scene['name']} (mirrored)" in names
    total = 2 * (len(FINISHED) + len(UNFINISHED))
    # Only the longstick (1.6 wide) cannot park in the goal zone beside a block.
    assert len(scenes) == (total if embodiment != "longstick" else total - 10), names


def test_a_reward_for_blocks_in_the_goal_has_a_positive_margin():
    report = check_scenes(
        BlocksInReward(palette.DEBRIS_OUTLINE["red"]), list(xmagical.EMBODIMENT_NAMES)
    )
    for entry in report.values():
        assert entry["finish_margin"] > 0
        worst, best = entry["worst_finished"], entry["best_unfinished"]
        assert entry["finish_margin"] == pytest.approx(worst["reward"] - best["reward"])
        assert worst["name"].startswith("3 in") and best["name"].startswith("2 in")
        top = entry["best_finished"]
        assert entry["optimum_margin"] == pytest.approx(top["reward"] - best["reward"])
        assert entry["optimum_margin"] >= entry["finish_margin"]


def test_a_reward_for_parking_in_the_goal_zone_has_a_negative_margin():
    report = check_scenes(PixelReward(palette.ROBOT_OUTLINE), ["mediumstick"])
    entry = report["mediumstick"]
    assert entry["finish_margin"] < 0
    assert "parked" in entry["best_unfinished"]["name"]
    # The robot seen in the goal band is all it pays for: finishing adds nothing.
    assert entry["optimum_margin"] <= 0
    rewards = {s["name"]: s["reward"] for s in entry["scenes"]}
    assert rewards["2 in, robot parked in the goal zone"] > rewards["3 in, robot aside"]


def test_placing_a_scene_moves_the_whole_robot_and_is_read_by_the_goal_test():
    env = xmagical.make_env("gripper").unwrapped
    env.reset(seed=0)
    env.place([(0.16, 0.96), (0.64, 0.96), (-0.8, 0.0)], (0.4, 0.1, np.pi / 2))
    assert env.eval_score() == pytest.approx(2 / 3)
    assert tuple(env.robot.body.position) == pytest.approx((0.4, 0.1))
    for finger in env.robot.fingers:  # the fingers turned with the body, still attached
        assert np.hypot(*(finger.position - env.robot.body.position)) == pytest.approx(
            0.0922, abs=1e-3
        )
        assert finger.position.x < 0.4
    assert all(eye.angle == pytest.approx(np.pi / 2) for eye in env.robot.eyes)
    with pytest.raises(xmagical.XMagicalError, match="3 debris positions"):
        env.place([(0.0, 0.0)], (0.0, 0.0, 0.0))


def test_visualize_scenes_draws_the_picture(xmagical_goal_run, tmp_path):
    out = tmp_path / "scenes.png"
    args = ["visualize", "scenes", str(xmagical_goal_run), "-o", str(out)]
    result = CliRunner().invoke(app, [*args, "--embodiments", "gripper,longstick"])
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(out))
    assert image is not None and image.shape[1] > 2 * image.shape[0]  # rows of tiles
    bad = CliRunner().invoke(app, [*args, "--embodiments", "wheel"])
    assert bad.exit_code != 0 and "wheel" in bad.output and not out.with_suffix(".tmp").exists()
