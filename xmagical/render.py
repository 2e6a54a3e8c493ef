"""OpenCV rasteriser reproducing the original's look (docs/xmagical.md, "Rendering").

Polygons are filled without anti-aliasing from integer-rounded vertices, and outlined
2 px wide whatever the resolution. The allocentric view spans +-1.122 world units;
the egocentric one rotates the world by -robot.angle about the robot, which sits at
(0.5, 0.15) of the screen from the bottom.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from xmagical import palette
from xmagical.drawing import Polygon
from xmagical.physics import ARENA_HALF, GOAL_CENTRE, GOAL_SIZE

VIEW_HALF = ARENA_HALF * 1.02  # 1.122 world units each side of the centre
EGO_ROBOT_FROM_BOTTOM = 0.15
OUTLINE_PX = 2
GOAL_BOUNDS = (  # left, bottom, right, top: (-1.2, 0.76, 1.2, 1.16)
    GOAL_CENTRE[0] - GOAL_SIZE[0] / 2,
    GOAL_CENTRE[1] - GOAL_SIZE[1] / 2,
    GOAL_CENTRE[0] + GOAL_SIZE[0] / 2,
    GOAL_CENTRE[1] + GOAL_SIZE[1] / 2,
)
VIEWS = ("allo", "ego")


def _box(left: float, bottom: float, right: float, top: float) -> np.ndarray:
    return np.array([[left, bottom], [right, bottom], [right, top], [left, top]])


ARENA_BOX = _box(-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF)
GOAL_BOX = _box(*GOAL_BOUNDS)


def static_polygons(goal_colour: str) -> list[Polygon]:
    return [
        Polygon(ARENA_BOX, palette.ARENA_FILL, palette.ARENA_OUTLINE),
        Polygon(GOAL_BOX, palette.GOAL_FILL[goal_colour], palette.GOAL_OUTLINE[goal_colour]),
    ]


class Renderer:
    """Draws world polygons at one resolution; caches the static allocentric layer."""

    def __init__(self, resolution: int) -> None:
        self.resolution = int(resolution)
        self.scale = self.resolution / (2 * VIEW_HALF)
        self._static: dict[str, np.ndarray] = {}

    def _allo_pixels(self, verts: np.ndarray) -> np.ndarray:
        px = np.empty(verts.shape, dtype=np.float64)
        px[:, 0] = (verts[:, 0] + VIEW_HALF) * self.scale
        px[:, 1] = (VIEW_HALF - verts[:, 1]) * self.scale
        return np.rint(px).astype(np.int32)

    def _ego_transform(self, x: float, y: float, angle: float):
        c, s = math.cos(-angle), math.sin(-angle)
        rot = np.array([[c, s], [-s, c]]) * self.scale
        cx = 0.5 * self.resolution
        cy = (1.0 - EGO_ROBOT_FROM_BOTTOM) * self.resolution

        def transform(verts: np.ndarray) -> np.ndarray:
            px = (verts - (x, y)) @ rot
            px[:, 0] += cx
            px[:, 1] = cy - px[:, 1]
            return np.rint(px).astype(np.int32)

        return transform

    def _draw(self, img: np.ndarray, polygons: list[Polygon], transform) -> None:
        for poly in polygons:
            pts = transform(poly.vertices)
            cv2.fillPoly(img, [pts], poly.fill, lineType=cv2.LINE_8)
            if poly.outline is not None:
                cv2.polylines(img, [pts], True, poly.outline, OUTLINE_PX, cv2.LINE_8)

    def _blank(self) -> np.ndarray:
        return np.full((self.resolution, self.resolution, 3), palette.BACKGROUND, np.uint8)

    def render(
        self,
        goal_colour: str,
        polygons: list[Polygon],
        view: str,
        robot_pose: tuple[float, float, float],
    ) -> np.ndarray:
        """``polygons``: the moving scene in draw order; returns uint8 HxWx3 RGB."""
        if view == "allo":
            base = self._static.get(goal_colour)
            if base is None:
                base = self._blank()
                self._draw(base, static_polygons(goal_colour), self._allo_pixels)
                self._static[goal_colour] = base
            img = base.copy()
            self._draw(img, polygons, self._allo_pixels)
            return img
        transform = self._ego_transform(*robot_pose)
        img = self._blank()
        self._draw(img, static_polygons(goal_colour) + polygons, transform)
        return img
