# The TCC reward plus the sparse env reward (`--reward tcc --env-reward-weight 1`:
# reward learned+env, weight 1) on held-out longstick, where the TCC reward alone stops
# at two blocks of three (docs/results.md, "Earlier physics"): the encoder of
# rl-science.yaml (same settings, same cell IDs), SAC with the cpu-small preset, 75k steps,
# 3 seeds.
#
#   xirl sweep experiments/grids/rl-science-learned-env.yaml -o sweeps/rl-science-learned-env --jobs 2
#   xirl report sweeps/rl-science-learned-env -o sweeps/rl-science-learned-env/report
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [longstick]
  seeds: [0, 1, 2]
  presets: [cpu-small]
  variants:
    learned+env: {train-rl: [reward=learned+env, env_reward_weight=1.0]}
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=20]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
  train-rl: {}
