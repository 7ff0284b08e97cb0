# rl-baselines3-zoo hyperparameters for CA-DQN (use with --gym-packages cadqn_sb3).
# Values are SB3 DQN constructor kwargs verbatim. The conflict curriculum's later stages
# live in zoo_configs/dqn_conflict_3.yml and zoo_configs/dqn_conflict_mixed.yml.

CADQN-ConflictFree-v0:
  n_timesteps: !!float 3e4
  policy: cadqn_sb3.policies.ConflictFreePolicy
  policy_kwargs: "dict(net_arch=[32, 32])"
  replay_buffer_class: "get_class_by_name('cadqn_sb3.training.MaskedDictReplayBuffer')"
  learning_rate: !!float 1e-3
  buffer_size: 20000
  learning_starts: 500
  batch_size: 64
  gamma: 0.9
  target_update_interval: 250
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  callback:
    - cadqn_sb3.training.EpisodeMetricsCallback

# Stage 1 of the paper's curriculum: 2 robots.
CADQN-Conflict-v0:
  n_timesteps: !!float 6e4
  env_kwargs:
    n_robots: 2
    obs_mode: paper
  policy: cadqn_sb3.policies.ConflictPolicy
  policy_kwargs: "dict(net_arch=[64, 64, 64, 64])"
  replay_buffer_class: "get_class_by_name('cadqn_sb3.training.MaskedDictReplayBuffer')"
  learning_rate: !!float 1e-3
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.9
  target_update_interval: 500
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  callback:
    - cadqn_sb3.training.SelfPlayCallback
    - cadqn_sb3.training.EpisodeMetricsCallback
