# The results of the cpu preset (ResNet-18 at 112 px from random init, padded short
# videos; SAC at 1 update per env step) on the two bodies the paper's claims are read
# on: held-out mediumstick (250k steps) and longstick (75k), TCC against every baseline
# that runs here (ImageNet needs a local ResNet-18 checkpoint) and the sparse env
# reward, 3 seeds, 20 evaluation episodes. 120 scripted demos per body at 112 px.
#
# 5 algorithms x 2 bodies = 10 pretrainings of about an hour each on 2 cores (bf16);
# 6 rewards x 2 bodies x 3 seeds = 36 RL runs (mediumstick 1-2 hours each, longstick
# a third of that): days, run resumably over sessions. Its TCC mediumstick cells are
# learner-resnet.yaml's and its TCC pretrainings resnet-bodies.yaml's, its env
# mediumstick cells learner-mediumstick.yaml's utd1 runs (the same settings, the same
# cell IDs: copy their folders into the sweep folder and they are not run again).
#
#   xirl sweep experiments/grids/results-cpu.yaml -o sweeps/results-cpu --jobs 2
#   xirl report sweeps/results-cpu -o sweeps/results-cpu/report
setting: cross
axes:
  algorithms: [tcc, tcn, lifs, goal-classifier, simclr, env]
  embodiments: [mediumstick, longstick]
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
