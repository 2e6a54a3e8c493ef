"""Copy the text records of run folders (or a sweep) into the repository, to keep them.

Science runs live in ignored folders (``runs/``, ``sweeps/``) on the machine that made
them; a machine that is lost takes their curves with it. The records are small and are
all the reports read: this copies every ``.json``, ``.jsonl``, ``.yaml``, ``.md`` and
``.csv`` file under SOURCE to the same relative path under DEST, and nothing else (no
checkpoints, replay buffers, videos or frames). Of an RL run's ``metrics.jsonl`` it keeps
the evaluation lines only (those with an ``eval/`` key: ``eval/success`` against
``step``, and ``wall_time``), the lines the reports and figures read; the ``train/``
line logged every 1000 steps is left out (it made a 500k-step run's file 235 kB, its
evaluations 14 kB). ``rl_cross_embodiment.py DEST --embodiment EMB`` and ``xirl report
DEST`` then work from the copy as from the original.

    python experiments/keep_records.py sweeps/cpu-full records/cpu-full --done-only
    python experiments/keep_records.py runs/NAME records/NAME    # plain run folders

``--done-only`` (a sweep folder only) leaves out the records of cells that are not done
yet: a live sweep's RL run copied half way would draw as a short curve among whole ones
in a committed figure. Without it a running cell's records are copied too, so that a
machine lost mid-run loses little.

``--done-only`` also leaves what DEST holds of a cell kept there as done as it is: a
sweep folder does not outlive its machine, so a cell can be done twice (a pretraining
run again on a new checkout for the RL seeds still to come), and the records first kept
are the ones the results cite.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from xirl_core.errors import XirlError
from xirl_core.io import atomic_write_bytes
from xirl_core.sweep.cells import read_record
from xirl_core.sweep.plan import Cell, read_plan

RECORD_SUFFIXES = frozenset({".json", ".jsonl", ".yaml", ".md", ".csv"})
# checkpoints, videos and logs of runs; a dataset's split folders (a sweep's collect
# cell), whose per-demo JSON describes videos that are not kept (its dataset.json is)
SKIPPED_FOLDERS = frozenset({"checkpoints", "videos", "frames", "logs", "train", "valid"})


def records_under(source: Path) -> list[Path]:
    """The record files under ``source``, relative to it, sorted; hidden files, and
    whatever lies in checkpoint, video, frame, log or dataset split folders, are not
    records."""
    found = []
    for path in source.rglob("*"):
        rel = path.relative_to(source)
        if not path.is_file() or path.suffix not in RECORD_SUFFIXES:
            continue
        if any(part.startswith(".") or part in SKIPPED_FOLDERS for part in rel.parts):
            continue
        found.append(rel)
    return sorted(found)


def kept_bytes(rel: Path, data: bytes) -> bytes:
    """What is kept of the record ``rel`` read as ``data``: an RL run's ``metrics.jsonl``
    (one with an evaluation line) keeps its evaluation lines only, as they were written;
    every other record (a pretraining's ``metrics.jsonl``, whose ``valid/`` lines the
    reports read, included) is kept whole."""
    if rel.name != "metrics.jsonl":
        return data
    lines = data.decode("utf-8").splitlines(keepends=True)
    evals = [line for line in lines if _is_evaluation(line)]
    return "".join(evals).encode("utf-8") if evals else data


def _is_evaluation(line: str) -> bool:
    try:
        record = json.loads(line)
    except json.JSONDecodeError:
        return False  # a torn last line of a run still writing
    return isinstance(record, dict) and any(k.startswith("eval/") for k in record)


def left_as_kept(sweep: Path, dest: Path) -> list[Path]:
    """The folders and records, relative to ``sweep``, that ``--done-only`` does not copy:
    those of its cells without a done record (running, interrupted, failed or not
    started) and of the cells sharing a folder with one (a pretraining's, which its
    embed-goal cell writes the reward files into), so that a record is kept with its
    folder whole; and those of the cells ``dest`` already holds as done. An XirlError
    if ``sweep`` holds no plan (``read_plan``)."""
    cells = read_plan(sweep).cells

    def done(root: Path, cell: Cell) -> bool:
        return (read_record(root / cell.record) or {}).get("status") == "done"

    open_folders = {cell.path for cell in cells if not done(sweep, cell)}
    left = []
    for cell in cells:
        if cell.path in open_folders or done(dest, cell):
            left += [Path(cell.path), Path(cell.record)]
    return left


def keep_records(source: Path, dest: Path, done_only: bool = False) -> list[Path]:
    """Copy the records of ``source`` to ``dest`` (each file renamed into place whole, as
    ``kept_bytes`` keeps it); returns the relative paths copied. A record that is being
    written (a run's ``metrics.jsonl``) is copied as it is now; copying again later brings
    it up to date.
    ``done_only``: ``source`` is a sweep, and only its done cells' records not yet kept
    are copied (``left_as_kept``)."""
    skipped = left_as_kept(source, dest) if done_only else []
    copied = []
    for rel in records_under(source):
        if any(rel.is_relative_to(folder) for folder in skipped):
            continue
        data = kept_bytes(rel, (source / rel).read_bytes())
        target = dest / rel
        if target.is_file() and target.read_bytes() == data:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(target, data)
        copied.append(rel)
    return copied


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("source", type=Path)
    parser.add_argument("dest", type=Path)
    parser.add_argument(
        "--done-only", action="store_true", help="a sweep's done cells only (see above)"
    )
    args = parser.parse_args()
    if not args.source.is_dir():
        parser.error(f"{args.source} is not a folder")
    try:
        copied = keep_records(args.source, args.dest, args.done_only)
    except XirlError as exc:
        parser.error(str(exc))
    total = sum((args.dest / rel).stat().st_size for rel in copied)
    print(f"copied {len(copied)} record files ({total / 1024:.0f} kB) to {args.dest}")


if __name__ == "__main__":
    main()
