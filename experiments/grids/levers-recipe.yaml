# The recipe's levers on the cpu-small preset (no weight decay, small CNN depth
# following the image size), one at a time, on held-out mediumstick, up to the scene
# check (finish margin), no RL. The base is scenes-cpu.yaml's collect (120 demos per
# body at 96 px) and the cpu-small preset at 64 px; each variant changes one thing.
#
#   xirl sweep experiments/grids/levers-recipe.yaml -o sweeps/levers-recipe --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    base: {}
    px112: {collect: [image_size=112], pretrain: [data.image_size=112]}
    demos1000: {collect: [num_demos=1000]}
    pad: {pretrain: [data.short_videos=pad]}
    stepback30: {collect: [after_solved=30]}
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
