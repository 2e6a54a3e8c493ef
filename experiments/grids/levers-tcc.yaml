# TCC's finish margin, one lever of the recipe at a time (held-out mediumstick first,
# the body whose RL curves the reference's are compared with), on the corrected
# physics. The base is the cpu recipe of scenes-cpu.yaml; each variant changes one
# thing. Scene check only, no RL.
#
#   xirl sweep experiments/grids/levers-tcc.yaml -o sweeps/levers-tcc --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    base: {}
    temperature1: {pretrain: [loss.temperature=1.0]}
    iters6000: {pretrain: [train.max_iters=6000]}
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
