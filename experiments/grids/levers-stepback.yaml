# The step-back demos (`xirl collect --after-solved 30`: after the last block is in, the
# robot backs out and moves to a random spot, the finished scene shown with the robot
# anywhere), alone and with the 112 px encoder input, on held-out mediumstick, up to
# the scene check; the same base as levers-recipe.yaml.
#
#   xirl sweep experiments/grids/levers-stepback.yaml -o sweeps/levers-stepback --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    stepback30: {collect: [after_solved=30]}
    stepback30-px112:
      collect: [after_solved=30, image_size=112]
      pretrain: [data.image_size=112]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
