# Do the learner and the learned reward get past one block on the two bodies where SAC
# stalled at one block of three on the earlier physics (shortstick 0.35, gripper 0.37
# success after 500k steps of the env reward)? The cpu preset (ResNet-18 at 112 px,
# SAC at 1 update per env step), the sparse env reward and TCC's, 500k steps (the
# paper's budget for both bodies), seed 0 first. Its pretrainings are resnet-bodies.yaml's
# (the same cells).
#
#   xirl sweep experiments/grids/learner-hard.yaml -o sweeps/learner-hard --jobs 2
setting: cross
axes:
  algorithms: [env, tcc]
  embodiments: [shortstick, gripper]
  seeds: [0, 1, 2]
  presets: [cpu]
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=1]
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
  train-rl: {}
