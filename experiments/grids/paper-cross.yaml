# XIRL's cross-embodiment experiment (Zakka et al., CoRL 2021; docs/design/): for each
# held-out embodiment, an encoder pretrained on the demos of the other three, then SAC
# on the held-out one with that encoder's reward, 5 seeds each, with the reference
# implementation's values (preset paper: ResNet-18 from ImageNet at 112 px, 4000 TCC
# iterations; SAC 2 x 1024, batch 1024; RL steps per embodiment from the paper:
# longstick 75k, mediumstick 250k, shortstick 500k, gripper 500k).
#
# 5 algorithms x 4 held-out bodies x 5 seeds = 100 RL runs over 16 pretrainings (the
# ImageNet baseline trains none: its 4 encoder folders are cells of 0 iterations).
# Add `env` to the algorithms for the sparse env reward the paper also compares
# against (20 more RL runs, no pretraining).
#
#   xirl sweep experiments/grids/paper-cross.yaml --dry-run
#   xirl sweep experiments/grids/paper-cross.yaml --backend ray --ray-address auto
setting: cross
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
