# Does the cpu-small preset learn a cross-body progress embedding? (docs/design/presets.md,
# "Quality"; docs/results.md, "Earlier physics"). For each held-out body: TCC with the cpu
# preset on the other three, on the dataset of docs/results.md (120 scripted demos per
# body at 96 px: 12 valid videos each), its untrained control (the same encoder and
# seed, 0 iterations) and the same training in fp32 arithmetic (against the preset's
# auto: bf16 on a CPU with bf16 matrix units). The pretrainings log Kendall's tau of
# the held-out body's valid videos among themselves and against the other bodies'
# (valid/tau/EMB, valid/tau_cross/EMB in metrics.jsonl); eval-alignment adds the
# reward's Spearman against progress, and the report's encoders table the cross-body
# tau of each encoder.
#
# 12 pretrainings (the 4 untrained ones take seconds, the others 10-20 minutes each on
# 2 cores); one body's three: --only 'tcc-holdout-mediumstick'. The records of the
# first runs (records/quality, made by the script this grid replaced) are read by
# experiments/pretrain_quality.py.
#
#   xirl sweep experiments/grids/quality.yaml -o sweeps/quality --jobs 2
#   xirl report sweeps/quality -o sweeps/quality/report
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [gripper, shortstick, mediumstick, longstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    trained: {}
    untrained: {pretrain: [train.max_iters=0]}
    fp32: {pretrain: [train.precision=fp32]}
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=20]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
