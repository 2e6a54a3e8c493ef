# The smallest grid that runs every stage, for the tests (tests/test_sweep_*.py):
# 6 random-policy demos of 8 steps per body at 32 px, a 4-iteration TCC encoder of a
# few channels, SAC runs of 64 steps with 16-unit networks. Takes seconds.
setting: cross
axes:
  algorithms: [tcc, env]
  embodiments: [longstick]
  seeds: [0, 1]
  presets: [cpu]
stages:
  collect:
    set:
      - embodiments=longstick,gripper
      - num_demos=6
      - valid_fraction=0.34
      - image_size=32
      - policy=random
      - max_steps=8
  pretrain:
    set:
      - data.image_size=32
      - data.frames_per_video=4
      - data.videos_per_batch=2
      - data.load_workers=1
      - model.width=4
      - model.depth=2
      - model.embedding_dim=8
      - train.max_iters=4
      - train.log_every=2
      - train.eval_every=2
      - train.checkpoint_every=2
      - train.eval_batches=1
      - train.eval_videos=2
      - train.num_threads=1
      - train.tensorboard=false
      - train.device=cpu
  embed-goal: {}
  eval-alignment:
    set: [max_videos=2, rollouts=0]
  train-rl:
    set:
      - steps=64
      - seed_steps=16
      - num_envs=4
      - max_episode_steps=12
      - eval_every=32
      - eval_episodes=1
      - eval_videos=0
      - log_every=16
      - checkpoint_every=32
      - sac.hidden_sizes=16,16
      - sac.batch_size=8
      - device=cpu
