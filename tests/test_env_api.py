"""The gymnasium API of the X-MAGICAL SweepToTop envs: IDs, spaces, horizons, rendering,
seeding and the variants' random draws."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import xmagical
from xmagical import palette, render, variants

ALL_IDS = xmagical.all_env_ids()
STICKS = ("shortstick", "mediumstick", "longstick")
EMBODIMENTS = ("gripper", *STICKS)
VARIANT_NAMES = ("Demo", "TestLayout", "TestShape", "TestColor", "TestDynamics", "TestAll")
# check_env warns that the state Box is unbounded; that is deliberate (positions, cos/sin).
UNBOUNDED_WARNING = "ignore:.*Box observation space m.* value is .*infinity"


def zero_action(env: gym.Env) -> np.ndarray:
    return np.zeros(env.action_space.shape, np.float32)


def debris_xy(env: gym.Env) -> np.ndarray:
    return np.array([tuple(d.body.position) for d in env.unwrapped.debris])


# -- IDs -------------------------------------------------------------------------------
def test_ninety_six_distinct_ids_with_the_documented_scheme():
    assert len(ALL_IDS) == 96
    assert len(set(ALL_IDS)) == 96
    expected = {
        f"xmagical/SweepToTop-{e}-{o}-{v}-{var}-v0"
        for e in ("Gripper", "Shortstick", "Mediumstick", "Longstick")
        for o in ("Pixels", "State")
        for v in ("Allo", "Ego")
        for var in VARIANT_NAMES
    }
    assert set(ALL_IDS) == expected
    assert all(env_id in gym.registry for env_id in ALL_IDS)


@pytest.mark.filterwarnings(UNBOUNDED_WARNING)
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_every_id_makes_and_passes_check_env(env_id):
    kwargs = {"resolution": 64} if "-Pixels-" in env_id else {}
    env = gym.make(env_id, **kwargs)
    inner = env.unwrapped
    assert isinstance(inner, xmagical.SweepToTopEnv)
    parts = env_id.split("/")[1].split("-")
    assert inner.embodiment == parts[1].lower()
    assert inner.observation == parts[2].lower()
    assert inner.view == parts[3].lower()
    assert inner.variant.name == parts[4]
    check_env(inner)
    env.close()


@pytest.mark.filterwarnings(UNBOUNDED_WARNING)
def test_check_env_passes_for_a_pixels_id_at_default_resolution():
    env = gym.make("xmagical/SweepToTop-Gripper-Pixels-Ego-TestAll-v0")
    assert env.observation_space.shape == (384, 384, 3)
    check_env(env.unwrapped)


def test_make_env_helper_builds_the_matching_registered_env():
    env = xmagical.make_env("longstick", "pixels", "ego", "TestShape", resolution=32)
    assert env.spec.id == "xmagical/SweepToTop-Longstick-Pixels-Ego-TestShape-v0"
    assert env.observation_space.shape == (32, 32, 3)
    # Defaults: state, allocentric, TestLayout (the setting XIRL uses).
    env = xmagical.make_env("gripper")
    assert env.spec.id == "xmagical/SweepToTop-Gripper-State-Allo-TestLayout-v0"
    # Names are case-insensitive.
    assert xmagical.env_name("GRIPPER", "State", "ALLO", "testlayout") == env.spec.id
    # Extra kwargs reach gymnasium.make.
    env = xmagical.make_env("shortstick", max_episode_steps=7)
    env.reset(seed=0)
    for _ in range(6):
        assert not env.step(zero_action(env))[3]
    assert env.step(zero_action(env))[3]


# -- reset / step ----------------------------------------------------------------------
@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_reset_and_step_return_gymnasium_tuples(embodiment):
    env = xmagical.make_env(embodiment, variant="Demo")
    obs, info = env.reset(seed=0)
    assert isinstance(info, dict)
    assert info["eval_score"] == 0.0
    out = env.step(env.action_space.sample())
    assert len(out) == 5
    obs, reward, terminated, truncated, info = out
    assert obs.dtype == np.float32
    assert isinstance(reward, float)
    assert reward in (0.0, 1 / 3, 2 / 3, 1.0)
    assert terminated is False and truncated is False
    assert info["eval_score"] == reward


@pytest.mark.parametrize(
    ("embodiment", "horizon"), [(e, 50 if e == "longstick" else 100) for e in EMBODIMENTS]
)
def test_horizon_truncates_and_never_terminates(embodiment, horizon):
    assert xmagical.HORIZONS[embodiment] == horizon
    env = xmagical.make_env(embodiment, variant="Demo")
    env.reset(seed=0)
    # Drive straight up: the longstick solves Demo early, and still nothing terminates.
    action = zero_action(env)
    action[0] = 1.0
    for t in range(1, horizon + 1):
        _, _, terminated, truncated, _ = env.step(action)
        assert terminated is False
        assert truncated is (t == horizon)


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_state_observation_shapes(embodiment):
    env = xmagical.make_env(embodiment, "state")
    dim = 17 if embodiment == "gripper" else 16
    assert env.observation_space.shape == (dim,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == ((3,) if embodiment == "gripper" else (2,))
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (dim,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("view", ["allo", "ego"])
@pytest.mark.parametrize("resolution", [48, 384])
def test_pixel_observation_shapes(view, resolution):
    kwargs = {} if resolution == 384 else {"resolution": resolution}
    env = xmagical.make_env("gripper", "pixels", view, "TestAll", **kwargs)
    assert env.observation_space.shape == (resolution, resolution, 3)
    assert env.observation_space.dtype == np.uint8
    obs, _ = env.reset(seed=2)
    assert obs.shape == (resolution, resolution, 3) and obs.dtype == np.uint8
    obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == (resolution, resolution, 3) and obs.dtype == np.uint8


# -- rendering -------------------------------------------------------------------------
@pytest.mark.parametrize("view", ["allo", "ego"])
def test_render_rgb_array_at_default_and_custom_resolution(view):
    env = xmagical.make_env("mediumstick", "state", view, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (384, 384, 3) and img.dtype == np.uint8
    env = xmagical.make_env("mediumstick", "state", view, render_mode="rgb_array", resolution=100)
    env.reset(seed=0)
    env.step(zero_action(env))
    img = env.render()
    assert img.shape == (100, 100, 3) and img.dtype == np.uint8
    # The picture holds more than the background: arena, goal, debris, robot colours.
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert {palette.ARENA_FILL, palette.GOAL_FILL["red"], palette.ROBOT_FILL} <= colours


def test_render_without_render_mode_returns_none():
    env = xmagical.make_env("shortstick")
    env.reset(seed=0)
    assert env.render() is None


def test_allo_and_ego_renders_differ_and_ego_follows_the_robot():
    allo = xmagical.make_env("shortstick", view="allo", variant="Demo", render_mode="rgb_array")
    ego = xmagical.make_env("shortstick", view="ego", variant="Demo", render_mode="rgb_array")
    for env in (allo, ego):
        env.reset(seed=0)
    a, e = allo.render(), ego.render()
    assert not np.array_equal(a, e)
    # Driving forward moves the robot across the allocentric image only.
    for env in (allo, ego):
        for _ in range(3):
            env.step([1.0, 0.0])
    assert not np.array_equal(allo.render(), a)
    e2 = ego.render()
    robot = np.all(e2 == palette.ROBOT_FILL, axis=-1)
    robot0 = np.all(e == palette.ROBOT_FILL, axis=-1)
    # The robot's own pixels stay put in the egocentric view (the world moves instead),
    # apart from the arena outline, which shares the robot's fill colour.
    np.testing.assert_array_equal(robot[250:360, 60:324], robot0[250:360, 60:324])


@pytest.mark.parametrize("view", ["allo", "ego"])
def test_pixel_observation_equals_render(view):
    env = xmagical.make_env(
        "gripper", "pixels", view, "TestColor", render_mode="rgb_array", resolution=80
    )
    obs, _ = env.reset(seed=4)
    np.testing.assert_array_equal(obs, env.render())
    obs, *_ = env.step([0.5, 0.3, 0.2])
    np.testing.assert_array_equal(obs, env.render())


def test_state_envs_never_render_during_reset_or_step(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("Renderer.render called")

    monkeypatch.setattr(render.Renderer, "render", boom)
    env = xmagical.make_env("gripper", "state", "ego", "TestAll", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    # The patch is live: a pixels env (or an explicit render) does hit it.
    with pytest.raises(AssertionError, match="Renderer.render called"):
        env.render()
    pixels = xmagical.make_env("gripper", "pixels", "ego", "TestAll", resolution=32)
    with pytest.raises(AssertionError, match="Renderer.render called"):
        pixels.reset(seed=0)


# -- determinism -----------------------------------------------------------------------
def rollout(env_id_parts, seed, steps=20, **kwargs):
    env = xmagical.make_env(*env_id_parts, render_mode="rgb_array", **kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    observations, rewards, renders = [obs], [], [env.render()]
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        action[0] = abs(action[0])  # head mostly up so that debris get pushed
        obs, reward, *_ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        renders.append(env.render())
    return observations, rewards, renders


@pytest.mark.parametrize(
    "parts",
    [
        ("gripper", "state", "allo", "TestAll"),
        ("longstick", "pixels", "ego", "TestLayout"),
    ],
)
def test_same_seed_and_actions_reproduce_everything(parts):
    first = rollout(parts, seed=7, resolution=64)
    second = rollout(parts, seed=7, resolution=64)
    for a, b in zip(first[0], second[0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert first[1] == second[1]
    for a, b in zip(first[2], second[2], strict=True):
        np.testing.assert_array_equal(a, b)
    # And a different seed gives a different episode.
    third = rollout(parts, seed=8, resolution=64)
    assert not np.array_equal(first[0][0], third[0][0])


def test_reset_with_the_same_seed_on_one_env_repeats_the_scene():
    env = xmagical.make_env("shortstick", variant="TestAll")
    obs_a, _ = env.reset(seed=11)
    scene_a = env.unwrapped.scene
    env.step([1.0, 0.5])
    obs_b, _ = env.reset(seed=11)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert env.unwrapped.scene == scene_a
    # Unseeded resets continue the env's generator: new scenes, not the same one again.
    scenes = {env.reset()[0].tobytes() for _ in range(5)}
    assert len(scenes) == 5


def test_different_seeds_give_different_testlayout_layouts():
    env = xmagical.make_env("longstick", variant="TestLayout")
    layouts = set()
    for seed in range(10):
        env.reset(seed=seed)
        layouts.add(tuple(np.round(debris_xy(env).ravel(), 6)))
    assert len(layouts) == 10


def test_seeding_does_not_touch_the_global_numpy_generator():
    # The original drew layouts from np.random; ours must use the env's own generator.
    env = xmagical.make_env("gripper", variant="TestAll")
    np.random.seed(0)  # noqa: NPY002
    expected = np.random.random()  # noqa: NPY002
    np.random.seed(0)  # noqa: NPY002
    env.reset(seed=3)
    assert np.random.random() == expected  # noqa: NPY002
    np.random.seed(1)  # noqa: NPY002
    env.reset(seed=3)
    scene_1 = env.unwrapped.scene
    np.random.seed(2)  # noqa: NPY002
    env.reset(seed=3)
    assert env.unwrapped.scene == scene_1


# -- variants --------------------------------------------------------------------------
def test_demo_layout_is_fixed():
    env = xmagical.make_env("gripper", variant="Demo")
    first = None
    for seed in range(5):
        env.reset(seed=seed)
        scene = env.unwrapped.scene
        assert scene.debris_xy == ((-0.5, 0.0), (0.0, 0.0), (0.5, 0.0))
        assert scene.debris_shapes == ("square",) * 3
        assert scene.debris_colours == ("red",) * 3
        assert scene.goal_colour == "red"
        assert scene.dynamics == xmagical.physics.Dynamics()
        assert all(d.body.angle == 0.0 for d in env.unwrapped.debris)
        first = first or scene
        assert scene == first


def test_testlayout_positions():
    env = xmagical.make_env("longstick", variant="TestLayout")
    ys, orders, picks = [], set(), set()
    for seed in range(60):
        env.reset(seed=seed)
        scene = env.unwrapped.scene
        xs = [x for x, _ in scene.debris_xy]
        y = {y for _, y in scene.debris_xy}
        assert len(y) == 1, "all three debris share one y"
        ys.append(y.pop())
        assert len(set(xs)) == 3
        assert set(xs) <= {-0.8, -0.32, 0.16, 0.64}
        orders.add(tuple(np.argsort(xs)))
        picks.add(frozenset(xs))
        assert scene.debris_shapes == ("square",) * 3
        assert scene.goal_colour == "red"
        np.testing.assert_allclose(debris_xy(env), scene.debris_xy)
    assert min(ys) >= -0.1 and max(ys) <= 0.5
    assert max(ys) - min(ys) > 0.4, "y should spread over U(-0.1, 0.5)"
    assert len(orders) > 1, "the three picks come in random order"
    assert len(picks) == 4, "every 3-of-4 subset turns up"


def test_testshape_draws_shapes_with_replacement():
    env = xmagical.make_env("shortstick", variant="TestShape")
    seen, repeats = set(), 0
    for seed in range(40):
        env.reset(seed=seed)
        scene = env.unwrapped.scene
        assert set(scene.debris_shapes) <= set(variants.SHAPES)
        seen |= set(scene.debris_shapes)
        repeats += len(set(scene.debris_shapes)) < 3
        assert scene.debris_xy == ((-0.5, 0.0), (0.0, 0.0), (0.5, 0.0))
        for name, debris in zip(scene.debris_shapes, env.unwrapped.debris, strict=True):
            if name == "circle":
                assert len(debris.shapes) == 1 and debris.shapes[0].radius == pytest.approx(0.12)
            elif name == "star":
                assert len(debris.shapes) == 6  # inner pentagon + five tips
            else:
                assert len(debris.shapes) == 1
                assert len(debris.shapes[0].get_vertices()) == (4 if name == "square" else 5)
    assert seen == set(variants.SHAPES)
    assert repeats > 0


def test_testcolor_draws_goal_and_debris_colours():
    env = xmagical.make_env(
        "shortstick", variant="TestColor", render_mode="rgb_array", resolution=128
    )
    goals, debris_colours = set(), set()
    for seed in range(30):
        env.reset(seed=seed)
        scene = env.unwrapped.scene
        assert scene.goal_colour in variants.COLOURS
        assert set(scene.debris_colours) <= set(variants.COLOURS)
        goals.add(scene.goal_colour)
        debris_colours |= set(scene.debris_colours)
        img = env.render()
        # Goal band (world y ~ 1.0) and the middle debris' centre show the drawn colours.
        assert tuple(img[7, 64]) == palette.GOAL_FILL[scene.goal_colour]
        assert tuple(img[64, 64]) == palette.DEBRIS_FILL[scene.debris_colours[1]]
    assert goals == set(variants.COLOURS)
    assert debris_colours == set(variants.COLOURS)


def test_testdynamics_draws_forces_in_range_and_applies_them():
    env = xmagical.make_env("gripper", variant="TestDynamics")
    draws = []
    for seed in range(20):
        env.reset(seed=seed)
        inner = env.unwrapped
        dyn = inner.scene.dynamics
        for name, (lo, hi) in variants.DYNAMICS_RANGES.items():
            assert lo <= getattr(dyn, name) <= hi
        draws.append(dyn)
        forces = {type(c).__name__: c.max_force for c in inner.robot.control_body.constraints}
        assert forces == {"PivotJoint": dyn.robot_pos_force, "GearJoint": dyn.robot_rot_force}
        assert [m.max_force for m in inner.robot.motors] == [dyn.finger_force] * 2
        for d in inner.debris:
            forces = {type(c).__name__: c.max_force for c in d.body.constraints}
            assert forces == {"PivotJoint": dyn.debris_pos_force, "GearJoint": dyn.debris_rot_force}
        assert inner.scene.debris_xy == ((-0.5, 0.0), (0.0, 0.0), (0.5, 0.0))
    assert len(set(draws)) == 20


def test_testall_randomises_every_factor():
    env = xmagical.make_env("gripper", variant="TestAll")
    scenes = []
    for seed in range(20):
        env.reset(seed=seed)
        scenes.append(env.unwrapped.scene)
    assert len({s.debris_xy for s in scenes}) == 20
    assert len({s.debris_shapes for s in scenes}) > 5
    assert len({s.debris_colours for s in scenes}) > 5
    assert len({s.goal_colour for s in scenes}) > 1
    assert len({s.dynamics for s in scenes}) == 20
