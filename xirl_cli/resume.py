"""The rules of ``--resume`` that every training command shares: a run is continued
only on purpose, from a folder of its kind that holds one, with its own settings."""

from __future__ import annotations

from pathlib import Path

from xirl_cli.errors import fail
from xirl_core.folder_kinds import refuse_other_kind
from xirl_core.run_folder import CONFIG_FILE


def resume_base(out: Path | None, preset: str | None, kind: str) -> Path:
    """The run folder ``--resume`` continues, one of ``kind`` (``xirl_core.folder_kinds``);
    refuses what cannot be resumed."""
    if out is None:
        fail("--resume needs --out, the run folder to continue")
    refuse_other_kind(out, kind)
    if not (out / CONFIG_FILE).is_file():
        fail(f"nothing to resume: {out} holds no run (no {CONFIG_FILE})")
    if preset is not None:
        fail("--preset cannot change a run being resumed; drop it, or use another --out")
    return out


def refuse_existing(run_dir: Path, resume: bool) -> None:
    """A folder holding a run is only continued on purpose."""
    if not resume and (run_dir / CONFIG_FILE).is_file():
        fail(f"{run_dir} already holds a run; add --resume to continue it, or another --out")
