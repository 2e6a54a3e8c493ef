"""Does `xirl pretrain --preset cpu` learn a cross-body progress embedding?

For each held-out embodiment: pretrain with the cpu preset on the other three, and
write the untrained control (same encoder, same seed, no training); both are scored on
the held-out embodiment's valid videos by Kendall's tau (stride 3) (a) among
themselves and (b) against the training embodiments' valid videos (the trainer's own
``valid/tau/{emb}`` and ``valid/tau_cross/{emb}`` records, with 20 videos per
embodiment). ``--fp32`` adds an fp32 run of one holdout, to compare with bf16.

    python experiments/pretrain_quality.py --data data/xm96 --holdouts gripper,shortstick
    python experiments/pretrain_quality.py --report          # table of what has finished

Every run resumes from its checkpoint, so the same command continues after a crash.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import xmagical
from xirl_core import run_folder as rf
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.io import atomic_write_bytes
from xirl_core.pretrain import pretrain, write_untrained_run

EMBODIMENTS = xmagical.EMBODIMENT_NAMES
EVAL_VIDEOS = 20


def config_for(data: Path, holdout: str, threads: int, precision: str) -> PretrainConfig:
    return resolve_layers(
        PretrainConfig,
        pretrain_preset("cpu"),
        {
            "data": {"root": str(data), "holdout": holdout},
            "train": {"num_threads": threads, "eval_videos": EVAL_VIDEOS, "precision": precision},
        },
    )


def run_one(root: Path, data: Path, holdout: str, threads: int, precision: str) -> None:
    config = config_for(data, holdout, threads, precision)
    name = f"tcc-holdout-{holdout}" + ("-fp32" if precision == "fp32" else "")
    print(f"== {name}", flush=True)
    pretrain(config, root / name, on_log=_print_eval, on_note=print)
    if precision != "fp32" and not (root / f"untrained-holdout-{holdout}").is_dir():
        write_untrained_run(config, root / f"untrained-holdout-{holdout}")


def _print_eval(record: dict) -> None:
    if any(k.startswith("valid/tau") for k in record):
        taus = {k.split("/", 1)[1]: round(v, 3) for k, v in record.items() if "tau" in k}
        print(record["iter"], taus, flush=True)


def held_out_figures(run: Path) -> dict | None:
    """The held-out embodiment's last tau figures, iterations and wall clock, or None."""
    if not (run / rf.METADATA_FILE).is_file():
        return None
    meta = rf.read_metadata(run, PRETRAINING_RUN)
    if meta.get("status") != "finished":
        return None
    hold = meta["holdout"]
    evals = [r for r in rf.read_metrics(run) if f"valid/tau/{hold}" in r]
    last = evals[-1]
    return {
        "tau": last[f"valid/tau/{hold}"],
        "tau_cross": last[f"valid/tau_cross/{hold}"],
        "iterations": meta["iterations"],
        "minutes": meta["wall_clock_s"] / 60,
        "precision": meta.get("precision"),
        "curve": [(r["iter"], r[f"valid/tau_cross/{hold}"]) for r in evals],
    }


def report(root: Path) -> str:
    lines = [
        "| held out | tau within (trained / untrained) | tau cross-body (trained / untrained) "
        "| gain (cross) | iterations | training minutes |",
        "|---|---|---|---|---|---|",
    ]
    results = {}
    for hold in EMBODIMENTS:
        trained = held_out_figures(root / f"tcc-holdout-{hold}")
        untrained = held_out_figures(root / f"untrained-holdout-{hold}")
        if trained is None or untrained is None:
            lines.append(f"| {hold} | not run | not run | | | |")
            continue
        results[hold] = {"trained": trained, "untrained": untrained}
        gain = trained["tau_cross"] - untrained["tau_cross"]
        lines.append(
            f"| {hold} | {trained['tau']:.3f} / {untrained['tau']:.3f} | "
            f"{trained['tau_cross']:.3f} / {untrained['tau_cross']:.3f} | {gain:+.3f} | "
            f"{trained['iterations']} | {trained['minutes']:.1f} |"
        )
    for run in sorted(root.glob("tcc-holdout-*-fp32")):
        figures = held_out_figures(run)
        if figures is not None:
            results[run.name] = figures
            lines.append(
                f"\n{run.name}: tau within {figures['tau']:.3f}, cross-body "
                f"{figures['tau_cross']:.3f} ({figures['minutes']:.1f} min)"
            )
    atomic_write_bytes(root / "quality.json", json.dumps(results, indent=1).encode())
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", type=Path, default=Path("data/xm96"))
    parser.add_argument("--out", type=Path, default=Path("runs/quality"))
    parser.add_argument("--holdouts", default=",".join(EMBODIMENTS))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--fp32", action="store_true", help="fp32 runs of --holdouts instead.")
    parser.add_argument("--report", action="store_true")
    args = parser.parse_args()
    if not args.report:
        for hold in args.holdouts.split(","):
            precision = "fp32" if args.fp32 else "auto"
            run_one(args.out, args.data, hold, args.threads, precision)
    print(report(args.out))


if __name__ == "__main__":
    main()
