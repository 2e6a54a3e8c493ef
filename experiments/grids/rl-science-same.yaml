# The paper's same-embodiment setting on the CPU (docs/results.md, "Earlier physics"):
# a TCC encoder trained on mediumstick's demos alone (the cpu-small preset, the dataset of
# rl-science.yaml), then SAC with the cpu-small preset on mediumstick, 250k steps, 3 seeds,
# to set beside rl-science.yaml's encoder that never saw a mediumstick.
#
#   xirl sweep experiments/grids/rl-science-same.yaml -o sweeps/rl-science-same --jobs 2
#   xirl report sweeps/rl-science-same -o sweeps/rl-science-same/report
setting: same
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
  train-rl: {}
