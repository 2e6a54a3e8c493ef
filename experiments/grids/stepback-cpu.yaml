# TCC on the step-back demos (`xirl collect --after-solved 30`) for the other three
# held-out bodies (held-out mediumstick is in levers-stepback.yaml), up to the scene
# check: whether the lever holds beyond one body.
#
#   xirl sweep experiments/grids/stepback-cpu.yaml -o sweeps/stepback-cpu --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [longstick, shortstick, gripper]
  seeds: [0]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2, after_solved=30]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
