"""Writes that fail under one folder, as a full disk, a read-only mount or a folder
without permission make them, for the commands' end-to-end write-failure tests.

Tests run as any user (root ignores permission bits, and mounting a small filesystem
needs privileges), so the faults are injected where Python writes: ``open`` for
writing, ``os.replace`` and ``os.mkdir`` under ``root``. Every file our code writes
goes through them (numpy's ``np.save`` and matplotlib's ``savefig`` open files with
``open``; torch checkpoints are serialised to bytes and written by
``xirl_core.io.atomic_write_bytes``).
"""

from __future__ import annotations

import builtins
import errno
import os
from pathlib import Path

import pytest


class _Filling:
    """A file whose writes raise ENOSPC once the disk's ``budget`` bytes are used up
    (the bytes that fit are written, as on a disk that fills)."""

    def __init__(self, inner, fault: WriteFault) -> None:
        self._inner, self._fault = inner, fault

    def write(self, data):
        room = self._fault.budget - self._fault.used
        if len(data) > room:
            self._inner.write(data[: max(0, room)])
            self._fault.used = self._fault.budget
            self._fault.hits += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), self._inner.name)
        self._fault.used += len(data)
        return self._inner.write(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self._inner.close()

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def __iter__(self):
        return iter(self._inner)


class WriteFault:
    """``code`` ENOSPC: writes under ``root`` succeed until ``budget`` bytes in all, then
    fail; EROFS or EACCES: every write, rename and new folder under ``root`` fails."""

    def __init__(self, root: Path, code: int, budget: int = 0) -> None:
        self.root = str(Path(root).resolve())
        self.code, self.budget, self.used, self.hits = code, budget, 0, 0

    def under(self, path) -> bool:
        try:
            resolved = os.path.abspath(os.fspath(path))
        except TypeError:  # a file descriptor
            return False
        return resolved == self.root or resolved.startswith(self.root + os.sep)

    def refuse(self, path) -> None:
        self.hits += 1
        raise OSError(self.code, os.strerror(self.code), os.fspath(path))

    def install(self, monkeypatch: pytest.MonkeyPatch) -> WriteFault:
        real_open, real_replace, real_mkdir = builtins.open, os.replace, os.mkdir

        def open_(file, mode="r", *args, **kwargs):
            writing = any(c in mode for c in "wax+")
            if not (writing and self.under(file)):
                return real_open(file, mode, *args, **kwargs)
            if self.code != errno.ENOSPC:
                self.refuse(file)
            return _Filling(real_open(file, mode, *args, **kwargs), self)

        def replace(src, dst, *args, **kwargs):
            if self.code != errno.ENOSPC and self.under(dst):
                self.refuse(dst)
            return real_replace(src, dst, *args, **kwargs)

        def mkdir(path, *args, **kwargs):
            if self.code != errno.ENOSPC and self.under(path):
                self.refuse(path)
            return real_mkdir(path, *args, **kwargs)

        monkeypatch.setattr(builtins, "open", open_)
        monkeypatch.setattr(os, "replace", replace)
        monkeypatch.setattr(os, "mkdir", mkdir)
        return self


def one_error_line(result) -> str:
    """The single ``error:`` line of a failed command (exit 1, no traceback)."""
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.exit_code == 1 and len(errors) == 1, result.output
    assert "Traceback" not in result.output, result.output
    return errors[0]
