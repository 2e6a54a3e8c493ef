"""The look shared by the toolkit's line figures, so that they read alike in a paper.

Colours are the Okabe-Ito palette (told apart with the common colour-vision
deficiencies and in greyscale print, unlike matplotlib's default cycle, whose
overlapping bands blend into brown); each line also has its own dash pattern and
end marker, so lines that coincide stay visible and a black-and-white copy still
tells them apart. Step axes read "50k", "1.5M" rather than 100000.
"""

from __future__ import annotations

from dataclasses import dataclass

from matplotlib.ticker import FuncFormatter

# Okabe & Ito (2008), yellow last: it is faint on white.
PALETTE: tuple[str, ...] = (
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#E69F00",  # orange
    "#56B4E9",  # sky blue
    "#000000",  # black
    "#F0E442",  # yellow
)
# Solid first; the others leave gaps through which a line drawn below shows.
DASHES: tuple[str | tuple[int, tuple[float, ...]], ...] = (
    "-",
    (0, (5.0, 2.0)),
    (0, (1.0, 1.5)),
    (0, (6.0, 2.0, 1.0, 2.0)),
)
END_MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "*")
BAND_ALPHA = 0.15
SUCCESS_LABEL = "eval success\n(fraction of debris in the goal)"
STEPS_LABEL = "env steps"


@dataclass(frozen=True)
class LineStyle:
    """How the i-th line of a figure is drawn."""

    colour: str
    dash: str | tuple[int, tuple[float, ...]]
    marker: str


def line_style(index: int) -> LineStyle:
    """The style of the ``index``-th line of a figure (the styles repeat after 8 lines)."""
    return LineStyle(
        PALETTE[index % len(PALETTE)],
        DASHES[index % len(DASHES)],
        END_MARKERS[index % len(END_MARKERS)],
    )


def format_steps(value: float, _pos: int | None = None) -> str:
    """A step count as a tick label: 500, 2.5k, 50k, 1.5M (a tick formatter's signature)."""
    magnitude = abs(value)
    for scale, suffix in ((1e6, "M"), (1e3, "k")):
        if magnitude >= scale:
            return f"{value / scale:.3g}{suffix}"
    return f"{value:.3g}"


STEPS_FORMATTER = FuncFormatter(format_steps)
