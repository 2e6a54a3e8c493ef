"""The base of every command's config: strict keys and a lossless YAML round trip.

Each command (collect, pretrain, train-rl...) has one pydantic model derived from
``XirlConfig``; the model is the only source of the command's settings, defaults and
help texts. ``extra="forbid"`` turns a misspelt YAML key into an error that names it
instead of a silently ignored setting.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict

from xirl_core.errors import XirlError
from xirl_core.io import atomic_write_bytes

C = TypeVar("C", bound="XirlConfig")


class XirlConfig(BaseModel):
    """A validated, YAML-serialisable settings object."""

    model_config = ConfigDict(extra="forbid", validate_default=True, validate_assignment=True)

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

    @classmethod
    def field_help(cls, name: str) -> str:
        """The field's description, for CLI help texts built from the model."""
        return cls.model_fields[name].description or ""
