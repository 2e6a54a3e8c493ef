"""Building a command's config from layers: preset, then YAML file, then flags, then ``--set``.

Every command that trains something (``xirl pretrain``, ``xirl train-rl``) resolves its
settings the same way, so a researcher learns one rule: later layers win, a key is a
dotted path into the model (``loss.temperature``), and the result is validated once,
as a whole, so an error names the key, the value and what is allowed. Layers are plain
nested dicts until the end; nothing is validated half-way.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar, get_args

import yaml
from pydantic import BaseModel

from xirl_core.errors import XirlError

M = TypeVar("M", bound=BaseModel)
SCIENTIFIC = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+")


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``; nested mappings merge, anything else replaces."""
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def flag_layer(flags: Mapping[str, Any]) -> dict[str, Any]:
    """Command-line flags as a layer: a dotted key (``train.max_iters``) nests, and a
    flag left out (None) is no setting at all, so it changes nothing below it."""
    out: dict[str, Any] = {}
    for key, value in flags.items():
        if value is None:
            continue
        *parents, last = key.split(".")
        node = out
        for name in parents:
            node = node.setdefault(name, {})
        node[last] = value
    return out


def parse_set(item: str) -> tuple[list[str], Any]:
    """``"a.b=value"`` -> (["a", "b"], value parsed as YAML: 3 -> int, [1, 2] -> list)."""
    key, sep, raw = item.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or not all(path):
        raise XirlError(f"--set expects key=value with a dotted key (a.b=1), got {item!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw  # not YAML: keep the text as it was typed
    if isinstance(value, str) and SCIENTIFIC.fullmatch(value.strip()):
        value = float(value)  # YAML 1.1 reads 1e-4 (no dot) as text; users mean a number
    return path, value


def check_path(
    model: type[BaseModel], path: list[str], data: Mapping[str, Any] | None = None
) -> None:
    """Refuse a dotted key that names no field, listing the fields at that level.

    ``data`` is the settings so far: a model whose section's type depends on another of
    its settings says which through a classmethod ``section_model(name, data)`` (the
    pretraining ``loss`` section is the chosen algorithm's)."""
    current: type[BaseModel] | None = model
    level: Any = data or {}
    for depth, name in enumerate(path):
        if current is None:
            parent = ".".join(path[:depth])
            raise XirlError(f"unknown setting {'.'.join(path)!r}: {parent} has no sub-keys")
        fields = current.model_fields
        if name not in fields:
            where = ".".join(path[:depth]) or "the top level"
            keys = ", ".join(fields) or "none"
            raise XirlError(f"unknown setting {'.'.join(path)!r}; keys at {where}: {keys}")
        chooser = getattr(current, "section_model", None)
        chosen = chooser(name, level if isinstance(level, Mapping) else {}) if chooser else None
        current = chosen or _sub_model(fields[name].annotation)
        level = level.get(name) if isinstance(level, Mapping) else None


def _sub_model(annotation: Any) -> type[BaseModel] | None:
    """The model a field holds (also inside ``X | None``), or None for a plain value."""
    for candidate in (annotation, *get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def apply_sets(model: type[BaseModel], data: Mapping[str, Any], sets: Iterable[str]) -> dict:
    """``data`` with each ``key=value`` of ``sets`` written at its dotted path."""
    out = copy.deepcopy(dict(data))
    for item in sets:
        path, value = parse_set(item)
        check_path(model, path, out)
        node = out
        for name in path[:-1]:
            if not isinstance(node.get(name), dict):
                node[name] = {}
            node = node[name]
        node[path[-1]] = value
    return out


def read_yaml_layer(path: Path, what: str = "config") -> dict[str, Any]:
    """A YAML file of settings as a nested dict (partial files are fine: they are a
    layer); ``what`` names the file in its one-line errors (config, grid)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise XirlError(f"{what} file not found: {path}") from None
    except (OSError, yaml.YAMLError) as exc:
        raise XirlError(f"cannot read {what} {path}: {' '.join(str(exc).split())}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise XirlError(f"{what} {path} must be a mapping of settings, got {type(data).__name__}")
    return data


def resolve_layers(
    model: type[M],
    *layers: Mapping[str, Any],
    sets: Iterable[str] = (),
) -> M:
    """Merge ``layers`` in order (later wins), apply ``sets`` on top, validate once.

    Commands pass preset, config file and their shorthand flags as layers, so
    ``--set`` is the last word: it is the most specific thing a user can type.
    """
    merged: dict[str, Any] = {}
    for layer in layers:
        merged = deep_merge(merged, layer)
    return model.model_validate(apply_sets(model, merged, sets))
