#!/usr/bin/env bash
# Sets up .venv (scripts/setup.sh), then runs the pipeline's main job on built-in
# defaults, small enough for a 2-core CPU: a demonstration dataset of all four
# embodiments and its heat-map figure, then a short TCC pretraining that holds out
# mediumstick (the small CNN of the cpu-small preset, cut to 600 iterations: minutes,
# where the cpu preset's ResNet-18 takes about 12), its goal embedding, its
# alignment scores (alignment.json, a table: no figure) and the reward plot of one
# held-out demo, and a short SAC run of the held-out body on that reward with its
# learning curve. Re-running resumes and skips finished work.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT="${XIRL_QUICKSTART_DIR:-data/quickstart}"
.venv/bin/xirl collect --num-demos 40 --workers 2 --out "$OUT"
.venv/bin/xirl visualize dataset "$OUT" -o "$OUT/heatmap.png"
RUN="${XIRL_QUICKSTART_RUN:-runs/quickstart/tcc-holdout-mediumstick}"
# a run resumes with its own settings (--preset cannot change them)
if [ -f "$RUN/config.yaml" ]; then START=(--resume); else START=(--preset cpu-small); fi
.venv/bin/xirl pretrain --data "$OUT" --holdout mediumstick --max-iters 600 \
    --out "$RUN" "${START[@]}"
.venv/bin/xirl embed-goal "$RUN"
.venv/bin/xirl eval-alignment "$RUN" --max-videos 4 --rollouts 5 --json "$RUN/alignment.json"
DEMOS=("$OUT/valid/mediumstick/"*)  # held-out demos; plot the first one's reward
.venv/bin/xirl visualize reward "${DEMOS[0]}" --run "$RUN" -o "$RUN/reward.png"
RL="${XIRL_QUICKSTART_RL:-runs/quickstart/rl/tcc-mediumstick-s0}"
if [ -f "$RL/config.yaml" ]; then
    .venv/bin/xirl train-rl --resume --out "$RL"
else
    .venv/bin/xirl train-rl --embodiment mediumstick --reward tcc --pretrained "$RUN" \
        --steps 6000 --eval-every 2000 --eval-episodes 5 --out "$RL"
fi
.venv/bin/xirl visualize curves "$RL" -o "$RL/curves.png" --title "quickstart: held-out mediumstick"
echo
echo "[quickstart] dataset:  $OUT  (manifest: $OUT/dataset.json)"
echo "[quickstart] heat map: $OUT/heatmap.png"
echo "[quickstart] encoder:  $RUN  (metrics: $RUN/metrics.jsonl)"
echo "[quickstart] reward:   $RUN/reward.json, alignment: $RUN/alignment.json, plot: $RUN/reward.png"
echo "[quickstart] policy:   $RL  (learning curve: $RL/curves.png; a real run takes 100k+ steps)"
