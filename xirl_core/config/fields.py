"""Field types shared by several commands' configs: embodiments, views, variants, sizes.

Names are matched case-insensitively and stored in the benchmark's canonical spelling;
a wrong name fails with a message that lists what is allowed.

Two kinds of embodiment name: ``EmbodimentName``/``EmbodimentList`` are X-MAGICAL's
bodies only (settings that make an env: collect, RL, sweep grids), while
``CategoryName``/``CategoryList`` are a dataset's category folders (pretraining and
evaluating on a user's own videos), where any folder name is fine and X-MAGICAL's
names still get their canonical spelling, so configs written before keep their values.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

import xmagical
from xirl_core.registry import Registry, UnknownNameError, unknown_name_message

# The embodiments in their fixed order (seeds derive from an embodiment's index here).
EMBODIMENTS: tuple[str, ...] = xmagical.EMBODIMENT_NAMES

SPLITS: tuple[str, ...] = ("train", "valid")

# Distances of a goal-distance reward (``xirl embed-goal --distance``);
# ``xirl_core.reward.distances.DISTANCES`` implements exactly these.
DISTANCE_NAMES = Registry.of_names(
    "distance",
    ("l2", "squared"),
    descriptions={"l2": "the reference's", "squared": "the paper's text"},
)


def canonical_name(kind: str, value: Any, allowed: tuple[str, ...] | list[str]) -> str:
    """``value`` in the spelling of ``allowed`` (case-insensitive); else an
    ``UnknownNameError`` (a ValueError) in the registries' one format."""
    for name in allowed:
        if isinstance(value, str) and name.lower() == value.strip().lower():
            return name
    raise UnknownNameError(unknown_name_message(kind, value, allowed))


def _embodiment(value: Any) -> str:
    return canonical_name("embodiment", value, EMBODIMENTS)


def _name_list(value: Any, name: Callable[[Any], str], needed: str) -> list[str]:
    """A list or a comma-separated string of names, each through ``name``,
    de-duplicated, order kept; ``needed`` says what an empty one lacks."""
    if isinstance(value, str):
        # Spaces around the commas are the separator's, not the names'.
        items: list[Any] = [part.strip() for part in value.split(",") if part.strip()]
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        raise ValueError(f"expected a list or a comma-separated string, got {value!r}")
    if not items:
        raise ValueError(needed)
    out: list[str] = []
    for item in items:
        canonical = name(item)
        if canonical not in out:
            out.append(canonical)
    return out


def parse_embodiments(value: Any) -> list[str]:
    """A list or a comma-separated string of X-MAGICAL embodiments, de-duplicated,
    order kept."""
    return _name_list(
        value, _embodiment, f"at least one embodiment is needed; allowed: {', '.join(EMBODIMENTS)}"
    )


def category_name(value: Any) -> str:
    """A dataset category: an X-MAGICAL embodiment (any case) in its canonical spelling,
    so a config says ``longstick`` however it was typed; any other name as written, if
    it can be a category folder's name (the dataset reader skips names starting with
    '.', so such a category could never be found)."""
    if not isinstance(value, str):
        raise ValueError(f"expected a category name (a folder of the dataset), got {value!r}")
    for name in EMBODIMENTS:
        if name.lower() == value.strip().lower():
            return name
    if not value or value != value.strip() or "/" in value or value.startswith("."):
        raise ValueError(
            f"{value!r} cannot be a category folder's name: it must be non-empty, "
            "without '/', a leading '.' or spaces at its ends"
        )
    return value


def parse_categories(value: Any) -> list[str]:
    """A list or a comma-separated string of dataset categories (``category_name``),
    de-duplicated, order kept."""
    return _name_list(
        value, category_name, "at least one category (a folder of the dataset) is needed"
    )


def _variant(value: Any) -> str:
    return canonical_name("variant", value, list(xmagical.VARIANTS))


EmbodimentName = Annotated[str, BeforeValidator(_embodiment)]
EmbodimentList = Annotated[list[str], BeforeValidator(parse_embodiments)]
CategoryName = Annotated[str, BeforeValidator(category_name)]
CategoryList = Annotated[list[str], BeforeValidator(parse_categories)]
VariantName = Annotated[str, BeforeValidator(_variant)]
View = Literal["allo", "ego"]
Split = Literal["train", "valid"]
# The env refuses renders under 16 px (xmagical.SweepToTopEnv).
ImageSize = Annotated[int, Field(ge=16, le=4096)]
Seed = Annotated[int, Field(ge=0)]
