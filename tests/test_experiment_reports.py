"""The experiment scripts' reports, on run folders made by hand: the tables they print
are the figures in docs/results.md, so their arithmetic is tested here."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pytest

from xirl_core.errors import XirlError

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def write_lines(path: Path, records: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def write_plan(sweep: Path, cells: list[dict], **extra) -> None:
    """A sweep.json of these cells (id and path; the stage, name and config a plan
    holds are made up: keep_records reads none of them)."""
    full = [{"stage": "train-rl", "name": Path(c["path"]).name, "config": {}, **c} for c in cells]
    plan = {"format": 1, "grid": {}, "cells": full, **extra}
    (sweep / "sweep.json").write_text(json.dumps(plan))


def test_rl_report_means_over_seeds_and_steps_to_threshold(tmp_path):
    rl = load("rl_cross_embodiment")
    for seed, values in enumerate([[0.2, 0.9, 1.0], [0.4, 0.7, 0.8]]):
        evals = [{"step": 5000 * (i + 1), "eval/success": v} for i, v in enumerate(values)]
        write_lines(tmp_path / f"tcc-longstick-s{seed}" / "metrics.jsonl", evals)
    write_lines(
        tmp_path / "env-longstick-s0" / "metrics.jsonl", [{"step": 5000, "eval/success": 0.1}]
    )
    table = rl.report(tmp_path, "longstick")
    tcc = next(line for line in table.splitlines() if line.startswith("| tcc"))
    assert tcc == "| tcc | 2 | 15,000 | 0.90 +- 0.10 | 0.90 | 10,000 |"
    assert "| untrained | 0 | | not run | | |" in table
    assert (tmp_path / "curves-longstick.png").stat().st_size > 1000


def test_rl_report_aligns_seeds_evaluated_at_different_cadences(tmp_path):
    rl = load("rl_cross_embodiment")
    every_5k = [(5000, 0.1), (10000, 0.5), (15000, 0.7), (20000, 0.9)]
    every_10k = [(10000, 0.7), (20000, 0.9)]
    for seed, evals in enumerate([every_5k, every_10k]):
        rows = [{"step": s, "eval/success": v} for s, v in evals]
        write_lines(tmp_path / f"env-longstick-s{seed}" / "metrics.jsonl", rows)
    table = rl.report(tmp_path, "longstick")
    env = next(line for line in table.splitlines() if line.startswith("| env"))
    assert env == "| env | 2 | 20,000 | 0.90 +- 0.00 | 0.90 | 20,000 |"  # means at 10k, 20k


@pytest.mark.parametrize("finished", [True, False])
def test_quality_report_reads_the_held_out_figures(tmp_path, finished):
    quality = load("pretrain_quality")
    for name, (tau, cross) in {"tcc": (0.9, 0.85), "untrained": (0.3, 0.25)}.items():
        run = tmp_path / f"{name}-holdout-gripper"
        write_lines(run / "metrics.jsonl", [{"iter": 3000, "valid/tau/gripper": tau,
                                              "valid/tau_cross/gripper": cross}])  # fmt: skip
        meta = {"status": "finished" if finished else "running", "holdout": "gripper",
                "iterations": 3000, "wall_clock_s": 600.0}  # fmt: skip
        (run / "metadata.json").write_text(json.dumps(meta))
    table = quality.report(tmp_path)
    row = next(line for line in table.splitlines() if line.startswith("| gripper"))
    if finished:
        assert row == "| gripper | 0.900 / 0.300 | 0.850 / 0.250 | +0.600 | 3000 | 10.0 |"
    else:
        assert row == "| gripper | not run | not run | | | |"


def test_rl_per_seed_table_shows_each_run_at_even_steps_and_its_minutes(tmp_path):
    rl = load("rl_cross_embodiment")
    evals = [{"step": 5000 * (i + 1), "eval/success": i / 10, "wall_time": 60.0 * (i + 1)}
             for i in range(4)]  # fmt: skip
    write_lines(tmp_path / "env-longstick-s1" / "metrics.jsonl", evals)
    table = rl.per_seed_table(tmp_path, "longstick", columns=2)
    assert table.splitlines() == [
        "| run | success every 10,000 steps | minutes |",
        "|---|---|---|",
        "| env-longstick-s1 | 0.10 0.30 | 4 |",
    ]
    assert rl.per_seed_table(tmp_path, "mediumstick") == ""


def test_keep_records_copies_the_text_records_only_and_the_report_reads_the_copy(tmp_path):
    keep = load("keep_records")
    rl = load("rl_cross_embodiment")
    src, dest = tmp_path / "runs", tmp_path / "kept"
    evals = [{"step": 5000, "eval/success": 0.5}, {"step": 10000, "eval/success": 0.9}]
    write_lines(src / "tcc-longstick-s0" / "metrics.jsonl", evals)
    (src / "tcc-longstick-s0" / "config.yaml").write_text("seed: 0\n")
    for junk in ("checkpoints/latest.pt", "checkpoints/meta.json", "videos/a.mp4", ".lock",
                 "buffer.npy", "logs/run.json", "valid/longstick/0/demo.json"):  # fmt: skip
        (src / "tcc-longstick-s0" / junk).parent.mkdir(parents=True, exist_ok=True)
        (src / "tcc-longstick-s0" / junk).write_bytes(b"x")
    assert keep.keep_records(src, dest) == [
        Path("tcc-longstick-s0/config.yaml"),
        Path("tcc-longstick-s0/metrics.jsonl"),
    ]
    assert {p.name for p in dest.rglob("*") if p.is_file()} == {"config.yaml", "metrics.jsonl"}
    assert keep.keep_records(src, dest) == []  # nothing new
    train = {"step": 15000, "train/updates": 5000, "wall_time": 9.0}
    write_lines(src / "tcc-longstick-s0" / "metrics.jsonl", [*evals, train])
    assert keep.keep_records(src, dest) == []  # a train line is not kept
    more = {"step": 15000, "eval/success": 1.0, "wall_time": 9.5}
    write_lines(src / "tcc-longstick-s0" / "metrics.jsonl", [*evals, train, more])
    assert keep.keep_records(src, dest) == [Path("tcc-longstick-s0/metrics.jsonl")]
    kept = (dest / "tcc-longstick-s0" / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line) for line in kept] == [*evals, more]
    table = rl.report(dest, "longstick")
    assert "| tcc" in table and "15,000" in table


def test_keep_records_keeps_a_pretrainings_metrics_and_a_run_not_evaluated_yet_whole(tmp_path):
    keep = load("keep_records")
    src, dest = tmp_path / "runs", tmp_path / "kept"
    pretrain = [{"iter": 10, "train/loss": 1.0}, {"iter": 10, "valid/tau/gripper": 0.5}]
    write_lines(src / "tcc-holdout-gripper" / "metrics.jsonl", pretrain)
    early = [{"step": 1000, "train/updates": 0, "wall_time": 1.0}]
    write_lines(src / "env-gripper-s0" / "metrics.jsonl", early)
    keep.keep_records(src, dest)
    for folder in ("tcc-holdout-gripper", "env-gripper-s0"):
        kept = dest / folder / "metrics.jsonl"
        assert kept.read_bytes() == (src / folder / "metrics.jsonl").read_bytes()


def test_keep_records_done_only_leaves_out_the_cells_of_a_sweep_not_done_yet(tmp_path):
    keep = load("keep_records")
    src, dest = tmp_path / "sweep", tmp_path / "kept"
    cells = [{"id": "a" * 64, "path": "rl/env-gripper-s0-aaaaaaaa"},
             {"id": "b" * 64, "path": "rl/env-gripper-s1-bbbbbbbb"},
             {"id": "c" * 64, "path": "rl/env-gripper-s2-cccccccc"}]  # fmt: skip
    (src / "cells").mkdir(parents=True)
    write_plan(src, cells)
    (src / "cells" / f"{'a' * 64}.json").write_text(json.dumps({"status": "done"}))
    (src / "cells" / f"{'c' * 64}.json").write_text(json.dumps({"status": "failed"}))
    for cell in cells:
        write_lines(src / cell["path"] / "metrics.jsonl", [{"step": 5000}])
    assert keep.keep_records(src, dest, done_only=True) == [
        Path(f"cells/{'a' * 64}.json"),
        Path("rl/env-gripper-s0-aaaaaaaa/metrics.jsonl"),
        Path("sweep.json"),
    ]
    assert len(keep.keep_records(src, tmp_path / "all")) == 6  # + the other two, c's record
    (src / "sweep.json").unlink()
    with pytest.raises(XirlError, match="not a sweep folder"):
        keep.keep_records(src, dest, done_only=True)


def test_keep_records_done_only_keeps_the_first_records_of_a_cell_done_twice(tmp_path):
    keep = load("keep_records")
    src, dest = tmp_path / "sweep", tmp_path / "kept"
    pretrain, embed = "p" * 64, "e" * 64
    folder = "pretrain/tcn-holdout-gripper-pppppppp"
    cells = [{"id": pretrain, "path": folder}, {"id": embed, "path": folder}]
    (src / "cells").mkdir(parents=True)
    write_plan(src, cells)

    def finish(cell: str, run: int, loss: float) -> None:
        (src / "cells" / f"{cell}.json").write_text(json.dumps({"status": "done", "run": run}))
        write_lines(src / folder / "metrics.jsonl", [{"step": 10, "train/loss": loss}])

    finish(pretrain, 1, 0.5)
    # its folder waits for the embed-goal cell that writes into it, and its record with it
    assert keep.keep_records(src, dest, done_only=True) == [Path("sweep.json")]
    finish(embed, 1, 0.5)
    assert len(keep.keep_records(src, dest, done_only=True)) == 3  # 2 records, metrics
    finish(pretrain, 2, 0.6)  # a new checkout: both run again
    finish(embed, 2, 0.6)
    write_plan(src, cells, new=1)
    assert keep.keep_records(src, dest, done_only=True) == [Path("sweep.json")]
    assert json.loads((dest / folder / "metrics.jsonl").read_text())["train/loss"] == 0.5
    assert json.loads((dest / "cells" / f"{pretrain}.json").read_text())["run"] == 1
    assert len(keep.keep_records(src, dest)) == 3  # without --done-only: replaced
    assert json.loads((dest / folder / "metrics.jsonl").read_text())["train/loss"] == 0.6


def test_the_reports_read_the_kept_records_as_docs_results_quotes_them(tmp_path):
    """records/ is the only copy of these runs: the reports still read it (into a copy,
    as each writes its figure or JSON beside the runs)."""
    records = Path(__file__).resolve().parents[1] / "records"
    shutil.copytree(records / "rl-science", tmp_path / "rl-science")
    table = load("rl_cross_embodiment").report(tmp_path / "rl-science", "mediumstick")
    assert "| tcc | 3 | 250,000 | 0.55 +- 0.05 | 0.57 | not reached |" in table
    assert "| tcc_same | 3 | 250,000 | 0.44 +- 0.07 | 0.48 | not reached |" in table
    assert "| untrained-mediumstick-s0 | 0.00 0.00 0.00" in table
    shutil.copytree(records / "quality", tmp_path / "quality")
    table = load("pretrain_quality").report(tmp_path / "quality")
    assert "| mediumstick | 0.884 / 0.331 | 0.885 / 0.274 | +0.611 | 3000 | 9.6 |" in table
    kept = (records / "quality" / "quality.json").read_bytes()
    assert (tmp_path / "quality" / "quality.json").read_bytes() == kept
