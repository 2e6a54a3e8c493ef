"""Crash-safe file writes: write to a temporary name in the same folder, then rename.

``os.replace`` within one folder is atomic on POSIX and Windows, so a reader (or a
resumed run) sees either the old file or the complete new one, never half of it. The
readers and the file checksum beside them are the ones every module shares.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import secrets
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from xirl_core.errors import XirlError

TEMP_PREFIX = ".tmp-"


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks (checkpoints can be large): what
    ties a reward, a run or a dataset to the exact file it was made from."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def temp_sibling(path: Path, suffix: str = "") -> Path:
    """A fresh hidden name next to ``path``; ``suffix`` keeps an extension tools rely on."""
    token = f"{os.getpid()}-{secrets.token_hex(4)}"
    return path.with_name(f"{TEMP_PREFIX}{path.name}-{token}{suffix}")


def is_temp_name(name: str) -> bool:
    """Whether a file or folder name is one of ``temp_sibling``'s (stale after a crash)."""
    return name.startswith(TEMP_PREFIX)


def write_synced(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and wait until it is on disk (before a rename publishes it)."""
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` is never seen half written."""
    path = Path(path)
    tmp = temp_sibling(path)
    try:
        write_synced(tmp, data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_json(path: Path, obj: Any) -> None:
    """JSON with sorted keys and a final newline, so equal objects give equal bytes."""
    text = json.dumps(obj, indent=2, sort_keys=True) + "\n"
    atomic_write_bytes(path, text.encode("utf-8"))


def npy_bytes(array: np.ndarray) -> bytes:
    """The ``.npy`` encoding of ``array`` (no pickle: object arrays are refused)."""
    buf = io.BytesIO()
    np.save(buf, np.asarray(array), allow_pickle=False)
    return buf.getvalue()


def load_npy(path: Path) -> np.ndarray:
    """``np.load`` without pickles. A file that is not a plain array is damaged or
    foreign, so its error says that, not numpy's hint to load it "unsafely" with
    ``allow_pickle`` (running whatever code the file holds)."""
    try:
        return np.load(path, allow_pickle=False)
    except ValueError as exc:
        if "pickle" not in str(exc):
            raise
        raise ValueError(
            f"{path} is not a plain numpy array (damaged, or not written by xirl)"
        ) from None


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Every record of a JSON-lines file (none if it does not exist); a torn last line
    (a crash while appending) is skipped rather than failing the reader."""
    path = Path(path)
    if not path.is_file():
        return []
    records = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def check_writable(path: Path, what: str) -> None:
    """Refuse, before any work, an output whose folder cannot take it: the cause named
    (a file where the folder should be, no permission, a read-only disk), where the
    writer would fail only at the end and say less (OpenCV: "cannot open a video
    writer"). A missing folder is asked of its nearest existing parent, as ``staged``
    makes it."""
    if path.is_dir():
        raise XirlError(f"cannot write {what} {path}: it is a folder")
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise XirlError(f"cannot write {what} {path}: {folder} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise XirlError(
            f"cannot write {what} {path}: the folder {folder} is not writable ({reason})"
        ) from exc
