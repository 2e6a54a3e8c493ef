# The finish margin of every algorithm's encoder on every held-out body, on the
# corrected X-MAGICAL physics (docs/xmagical.md, "Fidelity"): the cpu recipe as the
# cpu-full grid ran it (120 scripted demos per body at 96 px, the cpu-small presets), up to
# the scene check, no RL. 5 algorithms x 4 bodies = 20 pretrainings (10-20 minutes
# each on 2 cores, two side by side).
#
#   xirl sweep experiments/grids/scenes-cpu.yaml -o sweeps/scenes-cpu --jobs 2
#   xirl report sweeps/scenes-cpu -o sweeps/scenes-cpu/report
setting: cross
axes:
  algorithms: [tcc, tcn, lifs, goal-classifier, simclr]
  embodiments: [mediumstick, longstick, shortstick, gripper]
  seeds: [0]
  presets: [cpu-small]
stages:
  collect:
    set: [num_demos=120, image_size=96, workers=2]
    resources: {cpus: 2}
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
