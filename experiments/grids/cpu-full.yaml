# The CPU version of the paper's cross-embodiment grid: every algorithm that runs on
# this machine (ImageNet needs a local ResNet-18 checkpoint, which it has not), the
# sparse env reward beside them, all four held-out bodies, 3 seeds, the `cpu` presets
# (small CNN at 64 px, 3000 iterations; SAC 2 x 256, the paper's steps per body). The
# dataset is the one docs/results.md uses: 120 scripted demos per body at 96 px.
#
# 5 algorithms x 4 bodies = 20 pretrainings; 6 rewards x 4 bodies x 3 seeds = 72 RL
# runs. On 2 cores, two cells side by side: a pretraining 10-20 minutes, an RL run 10
# (longstick) to 70 (gripper, shortstick) minutes on the faster of the machines of
# docs/results.md, twice that on the slowest (a shortstick run 2 h 10 min): days, so
# it runs resumably over sessions. cpu-baselines.yaml is its longstick + mediumstick
# part (same cell IDs: run it into the same folder and this grid skips what it
# finished).
#
#   xirl sweep experiments/grids/cpu-full.yaml --dry-run
#   xirl sweep experiments/grids/cpu-full.yaml -o sweeps/cpu-full
#   xirl report sweeps/cpu-full -o sweeps/cpu-full/report
setting: cross
axes:
  algorithms: [tcc, tcn, lifs, goal-classifier, simclr, env]
  embodiments: [longstick, mediumstick, shortstick, gripper]
  seeds: [0, 1, 2]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12]
  train-rl: {}
