"""The table of docs/design/presets.md's "Quality" from records/quality.

The runs were made before ``xirl sweep`` (``experiments/grids/quality.yaml`` runs them
now; ``xirl report`` reads that sweep): plain `xirl pretrain` run folders, per held-out
embodiment ``tcc-holdout-{emb}`` (the cpu preset on the other three),
``untrained-holdout-{emb}`` (its control: the same encoder and seed, never trained)
and ``tcc-holdout-{emb}-fp32``. This prints, per held-out embodiment, the finished
runs' last Kendall's tau of its valid videos among themselves and against the
training embodiments' (the trainer's ``valid/tau/{emb}`` and ``valid/tau_cross/{emb}``),
and writes the figures to ROOT/quality.json:

    python experiments/pretrain_quality.py records/quality
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import xmagical
from xirl_core import run_folder as rf
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.io import atomic_write_bytes

EMBODIMENTS = xmagical.EMBODIMENT_NAMES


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
    # indent 1, unsorted: the format of the quality.json kept in records/quality
    atomic_write_bytes(root / "quality.json", json.dumps(results, indent=1).encode())
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path, help="The run folders (records/quality).")
    args = parser.parse_args()
    if not args.root.is_dir():
        parser.error(f"{args.root} is not a folder")
    print(report(args.root))


if __name__ == "__main__":
    main()
