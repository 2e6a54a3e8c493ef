algo: tcc
preset: null
data:
  root: /data/xmagical
  embodiments: null
  holdout: null
  image_size: 16
  frames_per_video: 6
  videos_per_batch: 3
  short_videos: cut
  cache: true
  cache_dir: null
  load_workers: 1
model:
  encoder: small_cnn
  width: 4
  depth: 2
  embedding_dim: 8
  init: random
  weights: null
optim:
  lr: 0.001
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
  max_iters: 6
  seed: 1
  device: cpu
  num_threads: 1
  log_every: 2
  eval_every: 3
  eval_batches: 1
  checkpoint_every: 3
  keep_checkpoints: 3
  eval_videos: 10
  precision: auto
  channels_last: true
  tensorboard: true
  early_stopping_patience: null
  learning_check_after: 500
