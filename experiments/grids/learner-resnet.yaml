# Held-out mediumstick on the corrected physics, RL on the reference's encoder: ResNet-18
# at 112 px from random init, with padded short videos (levers-encoder.yaml's resnet18
# cell). Its scene check pays parking beside two blocks less than fetching the third
# (docs/results.md, "The recipe's levers"), where the small CNN of
# learner-mediumstick.yaml paid parking nearly as much. SAC at 1 update per env step,
# 250k steps, 3 seeds, 20 evaluation episodes, as learner-mediumstick.yaml's utd1 cells.
# The collect and pretrain cells are levers-encoder.yaml's (same settings, same IDs):
# copy its cells/, data/ and pretrain/ folders into the sweep folder to reuse them.
#
#   xirl sweep experiments/grids/learner-resnet.yaml -o sweeps/learner-resnet --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu]
  variants:
    resnet18:
      pretrain: [data.image_size=112, data.short_videos=pad, model.encoder=resnet18]
      train-rl: [updates_per_step=1.0]
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=1]
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
  train-rl: {}
