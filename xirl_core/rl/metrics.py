"""``metrics.jsonl`` of an RL run: one JSON object per line, each with ``step``.

``step`` counts env transitions (summed over the training envs); names are grouped
(``train/...``, ``eval/...``) beside it and ``wall_time``. ``xirl report`` reads
``eval/success`` (mean final eval_score) against ``step``.
A resumed run first drops the lines written after its checkpoint, so the steps it
replays are not logged twice.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from xirl_core.io import atomic_write_bytes, read_jsonl


def read_metrics(path: Path) -> list[dict[str, Any]]:
    """Every record of a metrics file (none if it does not exist)."""
    return read_jsonl(path)


def _clean(value: Any) -> Any:
    # JSON has no NaN/inf; null says "not available" without breaking readers.
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class MetricsLog:
    """Appends records to ``path``, one flushed line each."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def truncate_after(self, step: int) -> None:
        """Keep only the records with ``record["step"] <= step`` (atomically)."""
        kept = [r for r in read_metrics(self.path) if r.get("step", 0) <= step]
        text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in kept)
        atomic_write_bytes(self.path, text.encode("utf-8"))

    def write(self, record: dict[str, Any]) -> None:
        line = json.dumps({k: _clean(v) for k, v in record.items()}, sort_keys=True)
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line + "\n")
            f.flush()
