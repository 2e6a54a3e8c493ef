# The two levers of the scene check not measured yet, each on top of the best recipe so
# far (112 px demos, padded short videos: levers-combo.yaml's px112-pad, whose encoder
# the learner-mediumstick RL used): the reference's encoder, ResNet-18 at 112 px, from
# random init (no ImageNet weights can be fetched here; lr stays the cpu-small preset's 1e-4,
# the reference's 1e-5 being for fine-tuning ImageNet weights), and twice the frames
# per video (64; mediumstick's demos are 85 steps on average, so 32 frames skip every
# other step or more). Up to the scene check, no RL:
#
#   xirl sweep experiments/grids/levers-encoder.yaml -o sweeps/levers-encoder --jobs 2
setting: cross
axes:
  algorithms: [tcc]
  embodiments: [mediumstick]
  seeds: [0]
  presets: [cpu-small]
  variants:
    resnet18:
      pretrain: [data.image_size=112, data.short_videos=pad, model.encoder=resnet18]
    frames64:
      pretrain: [data.image_size=112, data.short_videos=pad, data.frames_per_video=64]
stages:
  collect:
    set: [num_demos=120, image_size=112, workers=1]
  pretrain:
    set: [train.num_threads=1, train.eval_videos=12]
  embed-goal: {}
  eval-alignment:
    set: [max_videos=12, scenes=true]
