# rl-baselines3-zoo hyperparameters for MaskablePPO (sb3-contrib) on CADQN-Mission-v0, one
# robot of the swarm mission learning beside CA-DQN teammates (use with --gym-packages
# cadqn_sb3). Values are MaskablePPO constructor kwargs verbatim; the env's
# action_masks() gives the CA-DQN mask. A starting point, not a tuned setting. rl-zoo 2.9
# lists no ppo_mask, so run rl-zoo's own train through the plugin's entry point, which adds it:
#   python -m cadqn_sb3.training.zoo train --algo ppo_mask --env CADQN-Mission-v0 --gym-packages cadqn_sb3 \
#     -conf zoo_configs/ppo_mask.yml --env-kwargs n_robots:3 -n 20000
CADQN-Mission-v0:
  n_timesteps: !!float 2e4
  policy: MlpPolicy
  n_envs: 2
  n_steps: 256
  batch_size: 128
  n_epochs: 5
  gamma: 0.99
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  policy_kwargs: "dict(net_arch=[64, 64])"
  monitor_kwargs: "dict(info_keywords=('is_success',))"
