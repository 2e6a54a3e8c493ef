#!/usr/bin/env bash
# Sets up .venv (scripts/setup.sh), then runs the pipeline's main job on built-in
# defaults, small enough for a 2-core CPU: a demonstration dataset of all four
# embodiments and its heat-map figure, then a short TCC pretraining that holds out
# mediumstick (the cpu preset, cut to 600 iterations). Re-running resumes and skips
# finished work.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT="${XIRL_QUICKSTART_DIR:-data/quickstart}"
.venv/bin/xirl collect --num-demos 40 --workers 2 --out "$OUT"
.venv/bin/xirl visualize dataset "$OUT" -o "$OUT/heatmap.png"
RUN="${XIRL_QUICKSTART_RUN:-runs/quickstart/tcc-holdout-mediumstick}"
if [ -f "$RUN/config.yaml" ]; then RESUME=(--resume); else RESUME=(); fi
.venv/bin/xirl pretrain --data "$OUT" --holdout mediumstick --max-iters 600 \
    --out "$RUN" "${RESUME[@]}"
echo
echo "[quickstart] dataset:  $OUT  (manifest: $OUT/dataset.json)"
echo "[quickstart] heat map: $OUT/heatmap.png"
echo "[quickstart] encoder:  $RUN  (metrics: $RUN/metrics.jsonl)"
