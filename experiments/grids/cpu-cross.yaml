# A cross-embodiment grid for a CPU: held-out mediumstick and longstick, the TCC reward
# against the sparse env reward, 3 seeds, preset cpu (small CNN at 64 px trained for
# 3000 iterations, SAC 2 x 256), 150 scripted demos per body at 64 px as in first
# light (docs/first-light.md), 100k RL steps. 2 pretrainings, 12 RL runs: about 5 hours
# on 2 cores with --jobs 2 (a pretraining takes 5-10 min, an RL run 15-20 min a core).
#
#   xirl sweep experiments/grids/cpu-cross.yaml --dry-run
#   xirl sweep experiments/grids/cpu-cross.yaml --jobs 2
#   xirl report sweeps/cpu-cross -o sweeps/cpu-cross/report
setting: cross
axes:
  algorithms: [tcc, env]
  embodiments: [mediumstick, longstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=150, valid_fraction=0.1, image_size=64, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=15]
  train-rl:
    set: [steps=100000]
