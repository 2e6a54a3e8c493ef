"""Debris shapes: the convex pieces pymunk collides and the outline the renderer draws.

Sizes are the original's: each shape is scaled from one size parameter, 0.12. How each
is built and where its mass sits follow the original too (docs/xmagical.md, "Fidelity"),
since the vertex order, the bevel and the moment all reach the solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk.autogeometry

SHAPE_SIZE = 0.12
SQUARE_SIDE = math.sqrt(math.pi) * SHAPE_SIZE  # 0.2127: the area of a circle of radius 0.12
SQUARE_BEVEL = 0.01 * SQUARE_SIDE  # 0.0021269; makes the AABB half-extent 0.1085
CIRCLE_RADIUS = SHAPE_SIZE
# A regular pentagon of the circle's area: 2.5 R^2 sin(72 deg) = pi 0.12^2, R = 0.137938.
PENTAGON_CIRCUMRADIUS = math.sqrt(math.pi * SHAPE_SIZE**2 / (2.5 * math.sin(2 * math.pi / 5)))
STAR_OUTER = 1.3 * SHAPE_SIZE  # 0.156
STAR_INNER = 0.5 * STAR_OUTER  # 0.078
CIRCLE_SIDES = 100  # circles are drawn as 100-gons, as the original


@dataclass(frozen=True)
class DebrisShape:
    """``pieces``: convex polygons (body frame) for physics; ``circle_radius`` replaces
    them for the circle and ``box_side`` for the square (a pymunk box keeps its corners
    in box order, where a polygon's are re-ordered by the convex hull, and the order
    reaches the contacts). ``outline``: one polygon to draw. ``bevel``: the pieces' or
    the box's radius.
    ``hull``: set when the body's moment is this polygon's rather than the pieces' (the
    original gives the star its convex hull's moment); otherwise the mass sits on the
    shapes and pymunk derives the body's mass and moment from them."""

    name: str
    pieces: tuple[np.ndarray, ...]
    outline: np.ndarray
    circle_radius: float | None = None
    box_side: float | None = None
    bevel: float = 0.0
    hull: np.ndarray | None = None


def regular_polygon(radius: float, sides: int, phase: float = math.pi / 2) -> np.ndarray:
    angles = phase + 2 * math.pi * np.arange(sides) / sides
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)


def _square() -> DebrisShape:
    h = SQUARE_SIDE / 2
    outline = np.array([[h, -h], [h, h], [-h, h], [-h, -h]])  # a pymunk box's corners
    return DebrisShape("square", (), outline, box_side=SQUARE_SIDE, bevel=SQUARE_BEVEL)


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
    # Chipmunk's exact convex decomposition of the closed outline, as the original.
    closed = [tuple(v) for v in outline] + [tuple(outline[0])]
    pieces = tuple(
        np.array([tuple(v) for v in piece])
        for piece in pymunk.autogeometry.convex_decomposition(closed, 0.0)
    )
    return DebrisShape("star", pieces, outline, hull=outer)


DEBRIS_SHAPES: dict[str, DebrisShape] = {
    s.name: s for s in (_square(), _pentagon(), _star(), _circle())
}
