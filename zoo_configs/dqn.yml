# rl-baselines3-zoo hyperparameters for CA-DQN (use with --gym-packages cadqn_sb3).
# Values are SB3 DQN constructor kwargs verbatim. One entry per env serves every stage of
# the conflict curriculum: scripts/train_curriculum.sh sets each stage's robots, budget and
# starting model on the command line (see the CADQN-Conflict-v0 entry).
# n_envs 8: one batched forward pass per 8 transitions (SB3 counts train_freq in steps of
# all envs; rl-zoo divides --eval-freq by n_envs). Conflict-free: train_freq 1 and
# gradient_steps 2, one gradient step per 4 transitions as train_freq 4 with one env.
# Conflict: batch 128 at one gradient step per 8 transitions (as many samples per
# transition, half the gradient steps). Measured: docs/decisions.md "Training speed".
# monitor_kwargs: the Monitor CSV records each episode's is_success (both envs put it in
# the final info), so `python -m rl_zoo3.plots.plot_train ... -y success` has data.
# Installed from a wheel, this file is cadqn_sb3/zoo_configs/dqn.yml inside the package
# (python -c "import cadqn_sb3; print(cadqn_sb3.zoo_config())").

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
  n_envs: 8
  train_freq: 1
  gradient_steps: 2
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  callback:
    - cadqn_sb3.training.EpisodeMetricsCallback

# The conflict policy. One entry serves every curriculum stage; scripts/train_curriculum.sh
# sets n_robots (2, then 3, then [2, 3, 4]) and obs_mode per stage with --env-kwargs, the
# stage budget with -n (40k, 40k, 200k) and continues each stage from the last with -i.
# Tuned on this 2-core machine (seed 0, 2,000 instances per count, greedy self-play):
#  - gamma 0.9: with -0.1 a step, staying until the 20-step limit is worth about -1, the
#    same as a collision, so neither looks like an escape (0.8 measured worse);
#  - extended mode: one-step TD (below) reached 100 % solved for 2-4 robots after the
#    curriculum; 20-step returns were better in stage 1 but worse after stage 3;
#  - paper mode: the script adds replay_buffer_kwargs n_steps=20 (Monte-Carlo returns
#    within the 20-step limit): 79 % / 72 % solved for 2 / 3 robots against 70 % / 73 %
#    with one-step TD (see docs/decisions.md on aliasing);
#  - exploration_final_eps 0.02 and a linearly decaying learning rate for the long mixed
#    stage, whose greedy quality otherwise oscillates; rl-zoo's EvalCallback keeps the best.
CADQN-Conflict-v0:
  n_timesteps: !!float 4e4
  env_kwargs:
    n_robots: 2
    obs_mode: paper
  policy: cadqn_sb3.policies.ConflictPolicy
  policy_kwargs: "dict(net_arch=[64, 64, 64, 64])"
  replay_buffer_class: "get_class_by_name('cadqn_sb3.training.MaskedDictReplayBuffer')"
  learning_rate: lin_1e-3
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.9
  target_update_interval: 500
  n_envs: 8
  train_freq: 1
  gradient_steps: 1
  # every env's self-play teammates in one forward pass of the live network
  vec_env_wrapper: cadqn_sb3.training.SelfPlayVecEnv
  exploration_fraction: 0.3
  exploration_final_eps: 0.02
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  callback:
    - cadqn_sb3.training.SelfPlayCallback
    - cadqn_sb3.training.EpisodeMetricsCallback
