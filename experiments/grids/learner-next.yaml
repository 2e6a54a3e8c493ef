# Held-out mediumstick on the corrected physics, next to learner-mediumstick.yaml's TCC
# cells (1 update per env step, 250k steps, seed 0 first): its policies push two blocks
# in and park, the scene check pricing the last push at -0.07 (docs/results.md,
# "Policies on the corrected physics"). Two ways past it, each its own labelled row:
#   frames64: the encoder of levers-encoder.yaml's frames64 cell (64 frames per video,
#     finish margin -0.169 against -0.249; parking beside two blocks paid less), XIRL;
#   learned+env: the same encoder as learner-mediumstick.yaml plus the sparse env
#     reward (weight 1), not XIRL: what the learned reward lacks, measured.
# The collect and pretrain cells are those of learner-mediumstick.yaml and
# levers-encoder.yaml (same settings, same IDs): copy their cells/, data/ and pretrain/
# folders into the sweep folder to reuse them.
#
#   xirl sweep experiments/grids/learner-next.yaml -o sweeps/learner-next --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    frames64:
      pretrain: [data.image_size=112, data.short_videos=pad, data.frames_per_video=64]
      train-rl: [updates_per_step=1.0]
    learned+env:
      pretrain: [data.image_size=112, data.short_videos=pad]
      train-rl: [updates_per_step=1.0, reward=learned+env, env_reward_weight=1.0]
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=1]
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
  train-rl: {}
