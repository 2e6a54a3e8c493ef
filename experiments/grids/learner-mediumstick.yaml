# The first RL on the corrected physics, held-out mediumstick, seeds 0-2: the sparse env
# reward with the cpu-small SAC (0.5 updates per env step) and with the reference's 1 update
# per step, and the TCC reward of the best recipe found by the scene check (112 px
# demos, padded short videos: levers-combo.yaml, same cells) with the cpu-small SAC. Run as
# two slices side by side, one job each and each in its own folder (a sweep locks its
# folder), so the encoder's chain does not wait behind the env runs, which start first
# in one sweep:
#
#   xirl sweep experiments/grids/learner-mediumstick.yaml -o sweeps/learner --only 'tcc-mediumstick-s0-*'
#   xirl sweep experiments/grids/learner-mediumstick.yaml -o sweeps/learner-env --only 'env-*'
#
# Seeds 1 and 2 (added once seed 0 had run; seed 0's cells keep their IDs) were run for
# the half-update SAC (variant utd05) first, in the encoder's folder. Made when the
# cpu-small preset was named cpu: the records' folder IDs (records/learner) hash that name.
setting: cross
axes:
  algorithms: [tcc, env]
  embodiments: [mediumstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
  variants:
    utd05: {pretrain: [data.image_size=112, data.short_videos=pad]}
    utd1:
      pretrain: [data.image_size=112, data.short_videos=pad]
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
