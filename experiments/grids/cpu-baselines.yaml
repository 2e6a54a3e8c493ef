# The baselines against TCC on the two bodies of docs/results.md: held-out
# longstick and mediumstick, the cpu-small presets, 3 seeds. It is the first part of
# cpu-full.yaml (same settings, same cell IDs): run both into one folder.
#
# 5 algorithms x 2 bodies = 10 pretrainings; 6 rewards x 2 bodies x 3 seeds = 36 RL runs.
#
#   xirl sweep experiments/grids/cpu-baselines.yaml -o sweeps/cpu-full
#   xirl report sweeps/cpu-full -o sweeps/cpu-full/report
setting: cross
axes:
  algorithms: [tcc, tcn, lifs, goal-classifier, simclr, env]
  embodiments: [longstick, mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
  train-rl: {}
