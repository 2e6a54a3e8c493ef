# First light (docs/first-light.md): does a CPU-trained TCC reward teach an unseen body?
# Held-out mediumstick: 150 scripted demos per body at 64 px; a TCC encoder trained for
# 4000 iterations on gripper, shortstick and longstick (the cpu-small preset, whose values
# first light chose) and its control, the same encoder and seed never trained (the
# `untrained` variant: 0 iterations); each reward checked against the env's progress
# on the held-out valid demos and 60 noisy-expert rollouts (eval-alignment); then SAC
# on mediumstick (the cpu-small preset, 100k steps) with each encoder's reward, the sparse
# env reward and the mean debris height (a hand-made dense reference), 3 seeds each.
#
# 2 pretrainings, 12 RL runs: about 65 minutes of RL on 2 cores, two runs side by side.
# The env and debris_height runs train no encoder, so both variants share them: the
# report lists them once per variant (the same runs).
#
#   xirl sweep experiments/grids/first-light.yaml --dry-run
#   xirl sweep experiments/grids/first-light.yaml -o sweeps/first-light --jobs 2
#   xirl report sweeps/first-light -o sweeps/first-light/report
setting: cross
axes:
  algorithms: [tcc, env, debris_height]
  embodiments: [mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
  variants:
    trained: {}
    untrained: {pretrain: [train.max_iters=0]}
stages:
  collect:
    set: [num_demos=150, valid_fraction=0.1, image_size=64, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.max_iters=4000, train.num_threads=1]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=15, rollouts=60]
  train-rl:
    set: [steps=100000]
