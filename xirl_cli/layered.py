"""One way to turn a training command's arguments into its validated config.

``xirl pretrain`` and ``xirl train-rl`` take their settings in the same layers, later
ones winning: the base (the preset, or with ``--resume`` the run's own config.yaml),
``--config FILE.yaml``, the shorthand flags, then each ``--set key=value``
(docs/guide/pretrain.md, "Settings"). The preset may depend on what the file and the
flags name (the algorithm's own preset values, the embodiment's step budget), so it is
chosen after both are read; a command whose flags imply further settings (train-rl's
``--reward`` gives the reward run) adds them as a last layer under ``--set``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel

from xirl_core.config.layers import deep_merge, flag_layer, read_yaml_layer, resolve_layers
from xirl_core.run_folder import CONFIG_FILE

M = TypeVar("M", bound=BaseModel)
Layer = Mapping[str, Any]


def resolve_command_config(
    model: type[M],
    *,
    preset: Callable[[Layer], Layer],
    resumed: Path | None,
    config_file: Path | None,
    flags: Mapping[str, Any],
    sets: Iterable[str] = (),
    implied: Callable[[Layer, Layer], Layer] | None = None,
) -> M:
    """The command's config: base, file, flags, ``implied``, then ``sets``, validated once.

    ``flags`` maps dotted keys to the values typed (None: flag left out); ``preset``
    gets the file and flags merged and returns the preset layer (not called when
    ``resumed`` names the run folder being continued); ``implied`` gets (base, what the
    user named: file and flags merged) and returns settings the flags imply."""
    file_layer = read_yaml_layer(config_file) if config_file is not None else {}
    given = flag_layer(flags)
    named = deep_merge(file_layer, given)
    base = read_yaml_layer(resumed / CONFIG_FILE) if resumed is not None else preset(named)
    layers = [base, file_layer, given]
    if implied is not None:
        layers.append(implied(base, named))
    return resolve_layers(model, *layers, sets=sets)
