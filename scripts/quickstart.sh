#!/usr/bin/env bash
# Sets up .venv (scripts/setup.sh), then runs the pipeline's main job on built-in
# defaults, small enough for a 2-core CPU: a demonstration dataset of all four
# embodiments and its heat-map figure. Re-running resumes and skips finished work.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT="${XIRL_QUICKSTART_DIR:-data/quickstart}"
.venv/bin/xirl collect --num-demos 40 --workers 2 --out "$OUT"
.venv/bin/xirl visualize dataset "$OUT" -o "$OUT/heatmap.png"
echo
echo "[quickstart] dataset:  $OUT  (manifest: $OUT/dataset.json)"
echo "[quickstart] heat map: $OUT/heatmap.png"
