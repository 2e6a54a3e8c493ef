algo: tcc
preset: cpu
data:
  root: /work/exp4/sweeps/levers-encoder/data/xmagical-d6333b04
  embodiments: null
  holdout: mediumstick
  image_size: 112
  frames_per_video: 64
  videos_per_batch: 4
  short_videos: pad
  cache: true
  cache_dir: null
  load_workers: 2
model:
  encoder: small_cnn
  width: null
  depth: 5
  embedding_dim: 32
  init: random
  weights: null
optim:
  lr: 0.0001
  weight_decay: 0.0
  betas:
  - 0.9
  - 0.999
loss:
  loss_type: regression_mse
  similarity: l2
  temperature: 0.1
  normalize_embeddings: false
  variance_lambda: 0.001
  huber_delta: 0.1
  label_smoothing: 0.1
  stochastic_matching: false
  num_cycles: null
  normalize_indices: true
augment:
  enabled: true
  crop:
    p: 1.0
    scale:
    - 0.8
    - 1.0
    ratio:
    - 0.75
    - 1.333
  color_jitter:
    p: 0.8
    brightness: 0.4
    contrast: 0.4
    saturation: 0.1
    hue: 0.1
  gray:
    p: 0.2
  blur:
    p: 0.2
    kernel_at_112: 13
    sigma:
    - 1.0
    - 2.0
train:
  max_iters: 3000
  seed: 1
  device: auto
  num_threads: 1
  log_every: 10
  eval_every: 250
  eval_batches: 4
  checkpoint_every: 250
  keep_checkpoints: 3
  eval_videos: 12
  precision: auto
  channels_last: true
  tensorboard: true
  early_stopping_patience: null
  learning_check_after: 500
