"""Field types shared by several commands' configs: embodiments, views, variants, sizes.

Names are matched case-insensitively and stored in the benchmark's canonical spelling;
a wrong name fails with a message that lists what is allowed.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

import xmagical

# The fixed order of the four embodiments. Seeds derive from an embodiment's index in
# this tuple, so it must never be reordered (append new embodiments at the end).
EMBODIMENTS: tuple[str, ...] = ("gripper", "shortstick", "mediumstick", "longstick")
if tuple(xmagical.EMBODIMENT_NAMES[: len(EMBODIMENTS)]) != EMBODIMENTS:  # pragma: no cover
    raise ImportError("xmagical.EMBODIMENT_NAMES changed order; seeding relies on it")

SPLITS: tuple[str, ...] = ("train", "valid")


def canonical_name(kind: str, value: Any, allowed: tuple[str, ...] | list[str]) -> str:
    """``value`` in the spelling of ``allowed`` (case-insensitive); else a ValueError."""
    for name in allowed:
        if isinstance(value, str) and name.lower() == value.strip().lower():
            return name
    raise ValueError(f"unknown {kind} {value!r}; allowed: {', '.join(allowed)}")


def parse_embodiments(value: Any) -> list[str]:
    """A list or a comma-separated string of embodiments, de-duplicated, order kept."""
    if isinstance(value, str):
        items: list[Any] = [part for part in value.split(",") if part.strip()]
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        raise ValueError(f"expected a list or a comma-separated string, got {value!r}")
    if not items:
        raise ValueError(f"at least one embodiment is needed; allowed: {', '.join(EMBODIMENTS)}")
    out: list[str] = []
    for item in items:
        name = canonical_name("embodiment", item, EMBODIMENTS)
        if name not in out:
            out.append(name)
    return out


def _variant(value: Any) -> str:
    return canonical_name("variant", value, list(xmagical.VARIANTS))


def _embodiment(value: Any) -> str:
    return canonical_name("embodiment", value, EMBODIMENTS)


EmbodimentName = Annotated[str, BeforeValidator(_embodiment)]
EmbodimentList = Annotated[list[str], BeforeValidator(parse_embodiments)]
VariantName = Annotated[str, BeforeValidator(_variant)]
View = Literal["allo", "ego"]
Split = Literal["train", "valid"]
# The env refuses renders under 16 px (xmagical.SweepToTopEnv).
ImageSize = Annotated[int, Field(ge=16, le=4096)]
Seed = Annotated[int, Field(ge=0)]
