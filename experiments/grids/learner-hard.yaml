# Does the learner get past one block on the two bodies where the cpu SAC stalled at one
# block of three on the earlier physics (shortstick 0.35, gripper 0.37 success after
# 500k steps of the env reward)? The sparse env reward on the corrected physics, the
# cpu SAC and the reference's 1 update per env step, 500k steps (the paper's budget for
# both bodies), seed 0 first:
#
#   xirl sweep experiments/grids/learner-hard.yaml -o sweeps/learner-hard --jobs 2
setting: cross
axes:
  algorithms: [env]
  embodiments: [shortstick, gripper]
  seeds: [0]
  presets: [cpu]
  variants:
    utd05: {}
    utd1: {train-rl: [updates_per_step=1.0]}
stages:
  train-rl: {}
