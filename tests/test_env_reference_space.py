"""The space each embodiment builds at a Demo reset, compared with a dump of the original
X-MAGICAL's (bodies, shapes and constraints in the order they are added, which is the
solver's order). The dumps live outside the repository (``XMAGICAL_REFS``, by default
``../shared/refs/xmagical``); without them the test is skipped."""

from __future__ import annotations

import json
import math

import numpy as np
import pymunk as pm
import pytest
from reference_recordings import REFS, require_refs

from xmagical.embodiments import EYE_SPRING_MAX_FORCE
from xmagical.sweep_to_top import SweepToTopEnv

EMBODIMENTS = ("gripper", "shortstick", "mediumstick", "longstick")
BODY_TYPES = {pm.Body.DYNAMIC: "dynamic", pm.Body.KINEMATIC: "kinematic", pm.Body.STATIC: "static"}


def _num(value) -> float:
    return math.inf if value == "inf" else -math.inf if value == "-inf" else float(value)


def _close(ours, theirs) -> bool:
    ours, theirs = (
        np.asarray(ours, np.float64),
        np.asarray([_num(v) for v in np.ravel(theirs)], np.float64).reshape(np.shape(theirs)),
    )
    return ours.shape == theirs.shape and np.allclose(ours, theirs, rtol=1e-12, atol=1e-15)


def _reference(embodiment: str) -> dict:
    return json.loads((REFS / "bodies" / f"{embodiment}.json").read_text())


def _space(embodiment: str) -> pm.Space:
    env = SweepToTopEnv(embodiment, "state", "allo", "Demo")
    env.reset(seed=0)
    return env.space


@pytest.fixture(scope="module", autouse=True)
def _refs():
    require_refs("bodies")


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_space_settings(embodiment):
    ref, space = _reference(embodiment)["space"], _space(embodiment)
    for key in ("iterations", "damping", "collision_slop", "collision_bias"):
        assert _close(getattr(space, key), ref[key]), key
    assert tuple(space.gravity) == tuple(ref["gravity"])
    assert space.collision_persistence == ref["collision_persistence"]
    assert space.sleep_time_threshold == math.inf


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_moving_bodies_in_order(embodiment):
    """Dynamic and kinematic bodies: order, mass, moment, pose. (pymunk 7 needs the
    walls' static body in the space, where the original left it out; static bodies
    take no part in the solve, so only the moving ones are compared in order.)"""
    ref, space = _reference(embodiment), _space(embodiment)
    theirs = [b for b in ref["bodies"] if b["type"] != "static"]
    ours = [b for b in space.bodies if b.body_type != pm.Body.STATIC]
    assert [BODY_TYPES[b.body_type] for b in ours] == [b["type"] for b in theirs]
    for body, want in zip(ours, theirs, strict=True):
        for key in ("mass", "moment", "angle", "angular_velocity"):
            assert _close(getattr(body, key), want[key]), (want["name"], key)
        for key in ("position", "velocity", "center_of_gravity"):
            assert _close(tuple(getattr(body, key)), want[key]), (want["name"], key)


def _body_index(ref: dict, space: pm.Space, body: pm.Body) -> str:
    """The role of a body, as the reference names it, found through the moving order."""
    if body is space.static_body:
        return "space.static_body"
    moving = [b for b in space.bodies if b.body_type != pm.Body.STATIC]
    if body in moving:
        return [b["name"] for b in ref["bodies"] if b["type"] != "static"][moving.index(body)]
    return "static"


def _ref_name(ref: dict, idx: int) -> str:
    body = ref["bodies"][idx]
    return body["name"] if body["type"] != "static" or body["is_space_static_body"] else "static"


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_shapes_in_order(embodiment):
    ref, space = _reference(embodiment), _space(embodiment)
    assert len(space.shapes) == len(ref["shapes"])
    for shape, want in zip(space.shapes, ref["shapes"], strict=True):
        assert type(shape).__name__ == want["kind"]
        assert _body_index(ref, space, shape.body) == _ref_name(ref, want["body"])
        for key in ("friction", "elasticity", "mass", "radius"):
            assert _close(getattr(shape, key), want[key]), (want["kind"], key)
        assert shape.sensor == want["sensor"]
        assert shape.collision_type == want["collision_type"]
        assert shape.filter.group == want["filter"]["group"]
        assert shape.filter.categories == want["filter"]["categories"]
        assert shape.filter.mask == want["filter"]["mask"]
        if want["kind"] == "Poly":
            verts = [tuple(v) for v in shape.get_vertices()]
            assert _close(verts, want["vertices"]), "vertices, in order"
        elif want["kind"] == "Segment":
            assert _close([tuple(shape.a), tuple(shape.b)], [want["a"], want["b"]])
        else:
            assert _close(tuple(shape.offset), want["offset"])


ATTRIBUTES = {
    "PivotJoint": ("anchor_a", "anchor_b"),
    "GearJoint": ("phase", "ratio"),
    "DampedRotarySpring": ("rest_angle", "stiffness", "damping"),
    "RotaryLimitJoint": ("min", "max"),
    "SimpleMotor": ("rate",),
}


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_constraints_in_solver_order(embodiment):
    ref, space = _reference(embodiment), _space(embodiment)
    assert [type(c).__name__ for c in space.constraints] == [c["kind"] for c in ref["constraints"]]
    for con, want in zip(space.constraints, ref["constraints"], strict=True):
        assert _body_index(ref, space, con.a) == _ref_name(ref, want["a"])
        assert _body_index(ref, space, con.b) == _ref_name(ref, want["b"])
        max_force = _num(want["max_force"])
        if want["kind"] == "DampedRotarySpring":
            # pymunk 5.6 ignores max_force on damped springs, pymunk 7 enforces it: inf
            # here gives the original's motion (docs/xmagical.md, "Fidelity").
            assert max_force == 0.001 and EYE_SPRING_MAX_FORCE == math.inf
            max_force = EYE_SPRING_MAX_FORCE
        assert con.max_force == max_force, want["kind"]
        for key in ("max_bias", "error_bias"):
            assert _close(getattr(con, key), want[key]), (want["kind"], key)
        assert con.collide_bodies == want["collide_bodies"]
        for key in ATTRIBUTES[want["kind"]]:
            value = getattr(con, key)
            value = tuple(value) if key.startswith("anchor") else value
            assert _close(value, want[key]), (want["kind"], key)
