"""The base of every command's config: strict keys and a lossless YAML round trip.

Each command (collect, pretrain, train-rl...) has one pydantic model derived from
``XirlConfig``; the model is the only source of the command's settings, defaults and
help texts. ``extra="forbid"`` turns a misspelt YAML key into an error that names it
instead of a silently ignored setting.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, model_validator

from xirl_core.config.smoke import SMOKE_CAPS, capped, smoke_run
from xirl_core.errors import XirlError
from xirl_core.io import atomic_write_bytes

C = TypeVar("C", bound="XirlConfig")


class XirlConfig(BaseModel):
    """A validated, YAML-serialisable settings object."""

    model_config = ConfigDict(extra="forbid", validate_default=True, validate_assignment=True)

    # Settings added after folders of this config were first written, with the value
    # that means "off" (what those folders did, and what their files, lacking the key,
    # load as): left out of the fingerprint at that value, so those folders fingerprint
    # as they always did (and resume); any other value shows as a difference.
    added_off_values: ClassVar[Mapping[str, Any]] = {}

    @model_validator(mode="before")
    @classmethod
    def _smoke_sizes(cls, data: Any) -> Any:
        """In a smoke run (``XIRL_DOCS_SMOKE``) every size is capped, given or default,
        here where every command's settings pass, so that no command is missed."""
        if not smoke_run() or not isinstance(data, dict):
            return data
        sizes = {}
        for name in SMOKE_CAPS.keys() & cls.model_fields.keys():
            value = data.get(name, cls.model_fields[name].default)
            if isinstance(value, int) and not isinstance(value, bool):
                sizes[name] = capped(name, value)
        return {**data, **sizes}

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON/YAML types only (paths become strings), in field order."""
        return self.model_dump(mode="json")

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    @classmethod
    def from_yaml(cls: type[C], text: str) -> C:
        data = yaml.safe_load(text)
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise XirlError(f"{cls.__name__} YAML must be a mapping, got {type(data).__name__}")
        return cls.model_validate(data)

    def save_yaml(self, path: Path) -> None:
        atomic_write_bytes(Path(path), self.to_yaml().encode("utf-8"))

    @classmethod
    def load_yaml(cls: type[C], path: Path) -> C:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise XirlError(f"cannot read config {path}: {exc.strerror or exc}") from exc
        return cls.from_yaml(text)

    def fingerprint(self, resumable: frozenset[str] = frozenset()) -> dict[str, Any]:
        """Flattened settings (dotted keys) a resumed run must share: every field but
        those named in ``resumable`` (a name also covers the fields nested under it) and
        those of ``added_off_values`` at their "off" value."""
        off = self.added_off_values
        return {
            k: v
            for k, v in flatten(self.to_dict()).items()
            if not any(k == r or k.startswith(f"{r}.") for r in resumable)
            and not (k in off and v == off[k])
        }

    @classmethod
    def field_help(cls, name: str) -> str:
        """The field's description, for CLI help texts built from the model."""
        return cls.model_fields[name].description or ""


def absolute_paths(config: C) -> C:
    """``config`` with every relative path (at any depth) made absolute against the
    working directory, ``..`` folded away.

    A run folder stores its config, and whatever reads it later (``--resume``, the
    reward of a pretraining run, ``embed-goal``) may run from another directory, where
    a relative dataset or reward path names another folder or none. Applied to a stored
    config of an older run (which kept paths as typed), it reads them as relative to
    the working directory, as that run did: the two compare equal when resumed from
    where the run was started.
    """
    updates: dict[str, Any] = {}
    for name, value in config:
        if isinstance(value, Path) and not value.is_absolute():
            updates[name] = Path(os.path.abspath(value.expanduser()))
        elif isinstance(value, XirlConfig):
            updates[name] = absolute_paths(value)
    return config.model_copy(update=updates) if updates else config


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as one level with dotted keys: {"a": {"b": 1}} -> {"a.b": 1}."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def settings_diff(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """``"key: old -> new"`` for every setting that differs (keys in sorted order)."""
    missing = object()
    lines = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, missing), new.get(key, missing)
        if a != b:
            shown_a = "(unset)" if a is missing else repr(a)
            shown_b = "(unset)" if b is missing else repr(b)
            lines.append(f"{key}: {shown_a} -> {shown_b}")
    return lines
