# The ResNet-18 encoder of levers-encoder.yaml (112 px demos, padded short videos,
# random init) on the other three held-out bodies, up to the scene check, no RL: is its
# finish margin positive on every held-out body (docs/results.md, "The recipe's
# levers")? Three pretrainings of about 1.5 core-hours each on 2 cores (bf16).
#
#   xirl sweep experiments/grids/resnet-bodies.yaml -o sweeps/resnet-bodies --jobs 2
#   xirl report sweeps/resnet-bodies -o sweeps/resnet-bodies/report
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [longstick, shortstick, gripper]
  seeds: [0]
  presets: [cpu]
  variants:
    resnet18:
      pretrain: [data.image_size=112, data.short_videos=pad, model.encoder=resnet18]
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=1]
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
