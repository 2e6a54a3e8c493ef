# Does the TCC reward teach a held-out body? (docs/results.md, "Earlier physics"). SAC with
# the cpu-small preset (the paper's steps: longstick 75k, mediumstick 250k) on held-out
# longstick and mediumstick, rewarded by the TCC encoder trained on the other three
# bodies (the pretrainings of quality.yaml: same settings, same cell IDs), by its
# untrained control (the `untrained` variant) and by the sparse env reward; 3 seeds,
# an evaluation every 5000 steps on 20 episodes. rl-science-learned-env.yaml adds the
# TCC reward plus the env reward on longstick, rl-science-same.yaml the encoder trained
# on mediumstick alone.
#
# 4 pretrainings, 18 RL runs (the env runs train no encoder: both variants share them,
# and the report lists them once per variant). The records of the first runs
# (records/rl-science, made by the script this grid replaced) are read by
# experiments/rl_cross_embodiment.py.
#
#   xirl sweep experiments/grids/rl-science.yaml -o sweeps/rl-science --jobs 2
#   xirl report sweeps/rl-science -o sweeps/rl-science/report
setting: cross
axes:
  algorithms: [tcc, env]
  embodiments: [longstick, mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
  variants:
    trained: {}
    untrained: {pretrain: [train.max_iters=0]}
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=20]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
  train-rl: {}
