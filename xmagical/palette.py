"""Colours of the original benchmark (RGB), as measured on its renders.

Fills are the measured values (docs/xmagical.md, "Rendering"). Outlines are the fill
darkened in HLS space (lightness x 0.9), and goal fills the fill lightened twice
(1 - lightness halved, roughly); the red and grey entries are pinned to the measured
figures.
"""

from __future__ import annotations

import colorsys

RGB = tuple[int, int, int]

BACKGROUND: RGB = (231, 231, 234)
ARENA_FILL: RGB = (255, 255, 255)
ARENA_OUTLINE: RGB = (162, 163, 175)
ROBOT_FILL: RGB = (162, 163, 175)
ROBOT_OUTLINE: RGB = (144, 145, 159)
FINGER_INNER: RGB = (231, 231, 234)
EYE_WHITE: RGB = (255, 255, 255)
PUPIL: RGB = (26, 26, 26)


def _hls_scale(rgb: RGB, lightness) -> RGB:
    h, light, s = colorsys.rgb_to_hls(*(c / 255.0 for c in rgb))
    return tuple(round(c * 255.0) for c in colorsys.hls_to_rgb(h, lightness(light), s))  # type: ignore[return-value]


def darken(rgb: RGB) -> RGB:
    return _hls_scale(rgb, lambda v: 0.9 * v)


def lighten_twice(rgb: RGB) -> RGB:
    # Fitted to the two measured goal fills (red, green): (1 - L) shrinks by 0.513.
    return _hls_scale(rgb, lambda v: 1.0 - 0.513 * (1.0 - v))


_BASE: dict[str, RGB] = {
    "red": (245, 129, 165),
    "green": (195, 208, 130),
    "blue": (135, 185, 211),
    "yellow": (254, 213, 123),
}

DEBRIS_FILL: dict[str, RGB] = dict(_BASE)
DEBRIS_OUTLINE: dict[str, RGB] = {k: darken(v) for k, v in _BASE.items()}
DEBRIS_OUTLINE["red"] = (243, 94, 141)
GOAL_FILL: dict[str, RGB] = {k: lighten_twice(v) for k, v in _BASE.items()}
GOAL_FILL["red"] = (250, 190, 209)
GOAL_FILL["green"] = (224, 231, 191)
# The goal's outline is the plain base colour (the measured red goal outline).
GOAL_OUTLINE: dict[str, RGB] = dict(_BASE)
