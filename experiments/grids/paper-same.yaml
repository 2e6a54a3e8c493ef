# XIRL's same-embodiment experiment (Zakka et al., CoRL 2021; docs/design/): for each
# embodiment, an encoder pretrained on that embodiment's own demos, then SAC on it
# with that encoder's reward, 5 seeds each, with the reference implementation's values
# (preset paper; RL steps per embodiment from the paper: longstick 75k, mediumstick
# 250k, shortstick 500k, gripper 500k).
#
# 5 algorithms x 4 embodiments x 5 seeds = 100 RL runs over 16 pretrainings (the
# ImageNet baseline trains none). Add `env` to the algorithms for the sparse env reward
# (20 more RL runs, the same cells as in paper-cross when both share a sweep folder).
#
#   xirl sweep experiments/grids/paper-same.yaml --dry-run
setting: same
axes:
  algorithms: [tcc, tcn, lifs, goal-classifier, imagenet]
  embodiments: [gripper, shortstick, mediumstick, longstick]
  seeds: [0, 1, 2, 3, 4]
  presets: [paper]
stages:
  collect:
    set: [num_demos=1000, valid_fraction=0.1, workers=8]
    resources: {cpus: 8}
  pretrain:
    resources: {cpus: 4, gpus: 1}
  embed-goal:
    set: [device=auto]
    resources: {cpus: 2, gpus: 0.5}
  eval-alignment:
    set: [device=auto]
    resources: {cpus: 2, gpus: 0.5}
  train-rl:
    resources: {cpus: 2, gpus: 0.2}
