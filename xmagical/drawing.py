"""What the renderer draws: polygons in world coordinates with a fill and an outline."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from xmagical.palette import RGB
from xmagical.shapes import CIRCLE_SIDES, regular_polygon


class Polygon(NamedTuple):
    """A filled polygon in world units; ``outline`` None draws no outline."""

    vertices: np.ndarray
    fill: RGB
    outline: RGB | None


UNIT_CIRCLE = regular_polygon(1.0, CIRCLE_SIDES)


def to_world(local: np.ndarray, x: float, y: float, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    out = local @ np.array([[c, s], [-s, c]])
    out[:, 0] += x
    out[:, 1] += y
    return out


def inset_convex(vertices: np.ndarray, distance: float) -> np.ndarray:
    """Shrink a convex polygon by moving every edge ``distance`` inwards."""
    v = np.asarray(vertices, dtype=np.float64)
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    if area2 < 0:  # make it counter-clockwise so inward normals point left
        v = v[::-1]
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # Offset line i: points p with n_i . p = n_i . v_i + d. New vertex i joins lines i-1, i.
    offs = np.sum(normals * v, axis=1) + distance
    out = np.empty_like(v)
    for i in range(len(v)):
        a = np.stack([normals[i - 1], normals[i]])
        out[i] = np.linalg.solve(a, np.array([offs[i - 1], offs[i]]))
    return out
