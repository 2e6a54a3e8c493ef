"""Debris shapes: the convex pieces pymunk collides and the outline the renderer draws.

Sizes are the spec's: every shape has about the area of a circle of radius 0.12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SQUARE_SIDE = math.sqrt(math.pi) * 0.12  # 0.2127
SQUARE_BEVEL = 0.00213  # 1% of the side; makes the AABB half-extent 0.1085
CIRCLE_RADIUS = 0.12
PENTAGON_CIRCUMRADIUS = 0.138  # side 0.1622
STAR_OUTER, STAR_INNER = 0.156, 0.078
CIRCLE_SIDES = 100  # circles are drawn as 100-gons, as the original


@dataclass(frozen=True)
class DebrisShape:
    """``pieces``: convex polygons (body frame) for physics; ``circle_radius`` replaces
    them for the circle. ``outline``: one polygon to draw. ``bevel``: the pieces' radius."""

    name: str
    pieces: tuple[np.ndarray, ...]
    outline: np.ndarray
    circle_radius: float | None = None
    bevel: float = 0.0


def regular_polygon(radius: float, sides: int, phase: float = math.pi / 2) -> np.ndarray:
    angles = phase + 2 * math.pi * np.arange(sides) / sides
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)


def _square() -> DebrisShape:
    h = SQUARE_SIDE / 2
    verts = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    return DebrisShape("square", (verts,), verts, bevel=SQUARE_BEVEL)


def _circle() -> DebrisShape:
    outline = regular_polygon(CIRCLE_RADIUS, CIRCLE_SIDES)
    return DebrisShape("circle", (), outline, circle_radius=CIRCLE_RADIUS)


def _pentagon() -> DebrisShape:
    verts = regular_polygon(PENTAGON_CIRCUMRADIUS, 5)
    return DebrisShape("pentagon", (verts,), verts)


def _star() -> DebrisShape:
    outer = regular_polygon(STAR_OUTER, 5)
    inner = regular_polygon(STAR_INNER, 5, phase=math.pi / 2 + math.pi / 5)
    outline = np.empty((10, 2))
    outline[0::2], outline[1::2] = outer, inner
    # Convex decomposition: the inner pentagon plus one triangle per point.
    tips = tuple(np.stack([inner[i - 1], outer[i], inner[i]]) for i in range(5))
    return DebrisShape("star", (inner, *tips), outline)


DEBRIS_SHAPES: dict[str, DebrisShape] = {
    s.name: s for s in (_square(), _pentagon(), _star(), _circle())
}
SHAPE_NAMES: tuple[str, ...] = tuple(DEBRIS_SHAPES)
