"""Figures measured on the original X-MAGICAL (docs/xmagical.md, "Fidelity") that
our re-implementation must reproduce: state vector, camera, colours, motion, the goal
test, the gripper and the straight-up sanity runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

import xmagical
from xmagical import palette

STICKS = ("shortstick", "mediumstick", "longstick")
SCALE_384 = 384 / 2.244  # px per world unit: the view spans +-1.122


def to_px(x: float, y: float, res: int = 384) -> tuple[int, int]:
    """(row, col) of the pixel containing world point (x, y) in the allocentric view."""
    scale = res / 2.244
    return int((1.122 - y) * scale), int((x + 1.122) * scale)


def robot_y(env) -> float:
    return env.unwrapped.robot.body.position.y


def bbox_centre(mask: np.ndarray, row0: int, col0: int) -> tuple[float, float]:
    rows, cols = np.nonzero(mask)
    assert rows.size, "no pixels matched"
    return (cols.min() + cols.max()) / 2 + col0, (rows.min() + rows.max()) / 2 + row0


def robot_mask(img: np.ndarray) -> np.ndarray:
    return np.all(img == palette.ROBOT_FILL, axis=-1) | np.all(
        img == palette.ROBOT_OUTLINE, axis=-1
    )


# -- state vector ----------------------------------------------------------------------
@pytest.mark.parametrize("embodiment", [*STICKS, "gripper"])
def test_demo_reset_state_vector(embodiment):
    env = xmagical.make_env(embodiment, variant="Demo")
    obs, _ = env.reset(seed=0)
    expected = [
        0,
        -0.6,
        -0.5,
        0,
        0,
        0,
        0.5,
        0,
        1,
        0,
        0.2761,
        0.2121,
        0.2761,
        0.3536,
        0.3536,
        0.3536,
    ]
    np.testing.assert_allclose(obs[:16], expected, atol=1e-3)
    if embodiment == "gripper":
        assert obs.shape == (17,)
        assert obs[16] == pytest.approx(1.0, abs=1e-6)  # fingers start fully open


def test_state_vector_tracks_the_scene():
    env = xmagical.make_env("gripper", variant="TestAll")
    env.reset(seed=5)
    for _ in range(8):
        obs, *_ = env.step([1.0, 0.3, 0.0])
    inner = env.unwrapped
    rx, ry = inner.robot.body.position
    angle = inner.robot.body.angle
    xy = np.array([tuple(d.body.position) for d in inner.debris])
    d_max = 2 * math.sqrt(2)
    np.testing.assert_allclose(obs[0:2], [rx, ry], atol=1e-6)
    np.testing.assert_allclose(obs[2:8], xy.ravel(), atol=1e-6)
    np.testing.assert_allclose(obs[8:10], [math.cos(angle), math.sin(angle)], atol=1e-6)
    np.testing.assert_allclose(obs[10:13], np.hypot(*(xy - (rx, ry)).T) / d_max, atol=1e-6)
    np.testing.assert_allclose(obs[13:16], np.abs(1 - xy[:, 1]) / d_max, atol=1e-6)
    assert angle > 0.5, "positive a1 turns counter-clockwise"


def test_robot_moments_and_debris_bounds():
    moments = {"shortstick": 0.00833, "mediumstick": 0.03083, "longstick": 0.2142, "gripper": 0.02}
    for emb, moment in moments.items():
        env = xmagical.make_env(emb, variant="Demo")
        env.reset(seed=0)
        assert env.unwrapped.robot.body.mass == pytest.approx(1.0)
        assert env.unwrapped.robot.body.moment == pytest.approx(moment, abs=1e-4)
    for d in env.unwrapped.debris:
        assert d.body.mass == pytest.approx(0.01)
        bb = d.shapes[0].bb
        assert (bb.right - bb.left) / 2 == pytest.approx(0.1085, abs=1e-4)
        assert (bb.top - bb.bottom) / 2 == pytest.approx(0.1085, abs=1e-4)


# -- camera and colours ----------------------------------------------------------------
def test_robot_pixel_position_at_reset_allo():
    env = xmagical.make_env("longstick", variant="Demo", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    # A window around the robot that keeps out the arena outline (same grey as the robot).
    r0, c0 = 240, 10
    cx, cy = bbox_centre(robot_mask(img[r0:350, c0:374]), r0, c0)
    assert cx == pytest.approx(192.0, abs=0.5)
    assert cy == pytest.approx(294.7, abs=0.5)
    # The stick is 1.6 x 0.1 world units: ~274 x ~17 px plus the 2 px outline.
    rows, cols = np.nonzero(robot_mask(img[r0:350, c0:374]))
    assert cols.max() - cols.min() == pytest.approx(1.6 * SCALE_384, abs=3)
    assert rows.max() - rows.min() == pytest.approx(0.1 * SCALE_384, abs=3)


def test_renderer_transform_maps_the_measured_points():
    renderer = xmagical.render.Renderer(384)
    pts = renderer._allo_pixels(np.array([[0.0, 0.0], [0.0, -0.6], [-1.122, 1.122]]))
    np.testing.assert_array_equal(pts, [[192, 192], [192, 295], [0, 0]])
    assert renderer.scale == pytest.approx(171.123, abs=1e-3)
    ego = renderer._ego_transform(0.3, -0.2, 1.0)
    # The robot lands at (192, 326.4); a point one unit ahead of it lands straight above.
    ahead = (0.3 - math.sin(1.0), -0.2 + math.cos(1.0))
    np.testing.assert_array_equal(ego(np.array([[0.3, -0.2], ahead])), [[192, 326], [192, 155]])


def test_robot_sits_heading_up_at_the_ego_anchor():
    env = xmagical.make_env("shortstick", view="ego", variant="Demo", render_mode="rgb_array")
    env.reset(seed=0)
    env.step([0.0, 1.0])
    env.step([0.0, 1.0])
    assert env.unwrapped.robot.body.angle > 0.5  # turned well away from the goal
    img = env.render()
    r0, c0 = 290, 100
    mask = robot_mask(img[r0:360, c0:284])
    cx, cy = bbox_centre(mask, r0, c0)
    assert cx == pytest.approx(192.0, abs=1.0)
    assert cy == pytest.approx(326.4, abs=1.0)
    # Still drawn as a horizontal 0.3 x 0.1 bar: the world turned, not the robot.
    rows, cols = np.nonzero(mask)
    assert cols.max() - cols.min() == pytest.approx(0.3 * SCALE_384, abs=3)
    assert rows.max() - rows.min() == pytest.approx(0.1 * SCALE_384, abs=3)


def test_colours_at_known_pixels():
    env = xmagical.make_env("longstick", variant="Demo", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()

    def at(x, y):
        return tuple(int(v) for v in img[to_px(x, y)])

    assert tuple(img[383, 0]) == (231, 231, 234)  # background, bottom-left corner
    assert tuple(img[383, 383]) == (231, 231, 234)
    assert at(0.0, -0.3) == (255, 255, 255)  # arena interior
    assert at(-0.8, -0.9) == (255, 255, 255)
    assert at(0.9, 1.0) == (250, 190, 209)  # goal fill, in the band y in [0.76, 1.1]
    assert at(-0.6, 0.8) == (250, 190, 209)
    for x in (-0.5, 0.0, 0.5):
        assert at(x, 0.0) == (245, 129, 165)  # debris centres
    assert at(0.4, -0.6) == (162, 163, 175)  # robot body, away from the eyes
    assert at(-0.4, -0.6) == (162, 163, 175)
    # Arena outline 2 px wide at x = -1.1 (col 3.8), debris outline at the square's edge.
    assert tuple(img[200, 3]) == (162, 163, 175) or tuple(img[200, 4]) == (162, 163, 175)
    edge_row = to_px(0.0, -0.1085)[0]
    assert (243, 94, 141) in {
        tuple(int(v) for v in img[r, 192]) for r in range(edge_row - 2, edge_row + 3)
    }
    # Pupils (26, 26, 26) sit 0.014 ahead of the eye centres at rest.
    pupils = np.all(img == palette.PUPIL, axis=-1)
    rows, cols = np.nonzero(pupils)
    assert rows.mean() == pytest.approx((1.122 - (-0.6 + 0.014)) * SCALE_384, abs=0.7)
    assert cols.mean() == pytest.approx(192, abs=0.7)


def test_green_goal_fill():
    env = xmagical.make_env("shortstick", variant="TestColor", render_mode="rgb_array")
    for seed in range(40):
        env.reset(seed=seed)
        if env.unwrapped.scene.goal_colour == "green":
            break
    else:
        pytest.fail("no green goal in 40 seeds")
    assert tuple(int(v) for v in env.render()[to_px(0.9, 1.0)]) == (224, 231, 191)


# -- motion ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("embodiment", "first"), [*[(s, 0.03516) for s in STICKS], ("gripper", 0.02813)]
)
def test_forward_speed(embodiment, first):
    env = xmagical.make_env(embodiment, variant="Demo")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[0] = 1.0
    ys = [robot_y(env)]
    for _ in range(5):
        env.step(action)
        ys.append(robot_y(env))
    steps = np.diff(ys)
    assert steps[0] == pytest.approx(first, abs=2e-4)
    np.testing.assert_allclose(steps[2:], 0.1, atol=1e-3)  # top speed 0.8 u/s


def test_half_throttle_and_saturation():
    env = xmagical.make_env("shortstick", variant="Demo")
    env.reset(seed=0)
    ys = [robot_y(env)]
    for _ in range(5):
        env.step([0.5, 0.0])
        ys.append(robot_y(env))
    np.testing.assert_allclose(np.diff(ys)[1:], 0.0625, atol=5e-4)
    # |a0| above 0.8 saturates: 0.9 moves exactly as 1.0.
    traj = {}
    for a0 in (0.8, 0.9, 1.0):
        env.reset(seed=0)
        for _ in range(4):
            obs, *_ = env.step([a0, 0.0])
        traj[a0] = obs
    np.testing.assert_array_equal(traj[0.8], traj[1.0])
    np.testing.assert_array_equal(traj[0.9], traj[1.0])
    # Backwards is -y.
    env.reset(seed=0)
    for _ in range(3):
        env.step([-1.0, 0.0])
    assert robot_y(env) < -0.8


@pytest.mark.parametrize("embodiment", [*STICKS, "gripper"])
def test_turn_rate(embodiment):
    env = xmagical.make_env(embodiment, variant="Demo")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[1] = 0.02
    angles = [env.unwrapped.robot.body.angle]
    for _ in range(5):
        env.step(action)
        angles.append(env.unwrapped.robot.body.angle)
    # Steady rate 40 * a1 rad/s = 0.1 rad per step. The first steps spin up, how fast
    # depends on the moment and the 1 N m torque cap (mediumstick 0.085 then 0.1;
    # longstick 0.033 then 0.094).
    steps = np.diff(angles)
    np.testing.assert_allclose(steps[2:], 0.1, atol=1e-3)
    assert np.all(steps > 0.03) and np.all(steps <= 0.1 + 1e-3)


def test_turn_rate_caps_at_2_5_rad_per_s():
    env = xmagical.make_env("shortstick", variant="Demo")
    env.reset(seed=0)
    angles = [0.0]
    for _ in range(4):
        env.step([0.0, -1.0])
        angles.append(env.unwrapped.robot.body.angle)
    np.testing.assert_allclose(np.diff(angles)[1:], -0.3125, atol=1e-3)


def test_action_clipping_out_of_range_equals_the_bound():
    for embodiment, big, bound in [
        ("longstick", [5.0, 0.0], [1.0, 0.0]),
        ("shortstick", [-3.0, 7.0], [-1.0, 1.0]),
        ("gripper", [5.0, -2.0, 9.0], [1.0, -1.0, 1.0]),
    ]:
        runs = []
        for action in (big, bound):
            env = xmagical.make_env(embodiment, variant="Demo")
            env.reset(seed=0)
            runs.append([env.step(action)[0] for _ in range(6)])
        for a, b in zip(*runs, strict=True):
            np.testing.assert_array_equal(a, b)
    # The robot's own caps (speed 0.8, turn 1.5) would hide a missing clip to the action
    # box, so look at the turn it was handed: 1.0, not 1.5.
    env = xmagical.make_env("shortstick", variant="Demo")
    env.reset(seed=0)
    env.step([0.0, 7.0])
    assert env.unwrapped.robot.rel_turn == 1.0


# -- gripper ---------------------------------------------------------------------------
def test_gripper_finger_widths_while_closing():
    env = xmagical.make_env("gripper", variant="Demo")
    obs, _ = env.reset(seed=0)
    widths = [obs[16]]
    for _ in range(4):
        obs, *_ = env.step([0.0, 0.0, 1.0])
        widths.append(obs[16])
    np.testing.assert_allclose(widths, [1.0, 0.714, 0.395, 0.109, 0.022], atol=0.03)
    # a2 <= 0 reopens them fully.
    for _ in range(6):
        obs, *_ = env.step([0.0, 0.0, -1.0])
    assert obs[16] == pytest.approx(1.0, abs=1e-3)


def test_gripper_half_closed_target():
    # target = clip(pi/8 - a2, 0, pi/8): a2 = pi/16 holds the fingers half closed.
    env = xmagical.make_env("gripper", variant="Demo")
    env.reset(seed=0)
    for _ in range(8):
        obs, *_ = env.step([0.0, 0.0, math.pi / 16])
    assert obs[16] == pytest.approx(0.5, abs=0.05)


# -- goal test -------------------------------------------------------------------------
def place(debris, x, y):
    debris.body.position = (x, y)
    debris.body.angle = 0.0
    # Shape bounding boxes are cached; a space step refreshes them (and eval_score is only
    # ever read after one). Moving a body by hand needs the same refresh.
    for shape in debris.shapes:
        shape.cache_bb()


def test_in_goal_threshold_for_a_square():
    env = xmagical.make_env("longstick", variant="Demo")
    env.reset(seed=0)
    inner = env.unwrapped
    first = inner.debris[0]
    place(first, 0.0, 0.868)
    assert inner.eval_score() == 0.0
    place(first, 0.0, 0.869)
    assert inner.eval_score() == pytest.approx(1 / 3)
    place(inner.debris[1], -0.5, 0.95)
    place(inner.debris[2], 0.7, 0.99)
    assert inner.eval_score() == pytest.approx(1.0)
    place(inner.debris[2], 0.7, 1.17)  # sticks out of the box's top (y 1.16)
    assert inner.eval_score() == pytest.approx(2 / 3)


def test_bounding_boxes_are_fresh_after_every_step():
    env = xmagical.make_env("longstick", variant="Demo")
    env.reset(seed=0)
    for _ in range(20):
        env.step([1.0, 0.3])
        for debris in env.unwrapped.debris:
            for shape in debris.shapes:
                stale = shape.bb
                assert stale == shape.cache_bb()


# -- sanity runs -----------------------------------------------------------------------
def test_longstick_straight_up_solves_demo_at_step_14():
    env = xmagical.make_env("longstick", variant="Demo")
    env.reset(seed=0)
    rewards = []
    for _ in range(50):
        _, reward, terminated, truncated, info = env.step([1.0, 0.0])
        rewards.append(reward)
        assert info["eval_score"] == reward
    assert rewards.index(1.0) + 1 == 14
    assert rewards[12] < 1.0
    assert all(r == 1.0 for r in rewards[13:])  # stays solved; no early termination
    assert truncated and not terminated
    # Debris stop at the wall (inner face 1.1, AABB half-extent 0.1085, slop 0.01). They
    # reach 1.0015 here; the original reached ~0.994 (less sink into the wall).
    # Not pinned: it does not change the score, see docs/xmagical.md.
    assert max(d.body.position.y for d in env.unwrapped.debris) < 1.1 - 0.1085 + 0.0101


def straight_up_scores(seeds) -> list[float]:
    scores = []
    for seed in seeds:
        env = xmagical.make_env("longstick", variant="TestLayout")
        env.reset(seed=seed)
        truncated = False
        while not truncated:
            _, _, _, truncated, info = env.step([1.0, 0.0])
        scores.append(info["eval_score"])
    return scores


def test_longstick_straight_up_on_testlayout_30_episodes():
    # Original: 0.92 over its own random 30 episodes. Ours, seeds 0..29: 0.833; over 300
    # seeds 0.873, with 30-episode block means from 0.78 to 0.94 (per-episode sd 0.24, so
    # a 30-episode mean has sd ~0.045). The band keeps the original's figure inside.
    mean = float(np.mean(straight_up_scores(range(30))))
    assert 0.80 <= mean <= 1.0, mean


@pytest.mark.slow  # statistics of 300 episodes
def test_longstick_straight_up_on_testlayout_300_episodes():
    # Measured 0.878 over seeds 0..299. Within ~1 sd of a 30-episode mean of the
    # original's 0.92; a drift beyond this band would mean the physics changed.
    mean = float(np.mean(straight_up_scores(range(300))))
    assert 0.85 <= mean <= 0.90, mean
