# The two levers that raised held-out mediumstick's cross-body tau most (112 px input,
# padded short videos), together; up to the scene check.
#
#   xirl sweep experiments/grids/levers-combo.yaml -o sweeps/levers-combo --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    px112-pad: {pretrain: [data.image_size=112, data.short_videos=pad]}
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
