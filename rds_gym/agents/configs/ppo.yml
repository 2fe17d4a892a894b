# PPO from scratch (stable-baselines3), rl-baselines3-zoo format: keyed by environment id.
# Train with rds_gym.agents.ppo.train("ppo", ...) or
#   python -m rl_zoo3.train --algo ppo --env rds_gym/LasaDraw-v0 --gym-packages rds_gym \
#       --conf-file rds_gym/agents/configs/ppo.yml --env-kwargs shape:"'Sshape'" demos:"[0, 1, 2]"
# (zoo's --env-kwargs replaces the env_kwargs below). Provisional: being tuned (results/bench/ppo_tuning.md).
rds_gym/LasaDraw-v0:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0

rds_gym/JointReshape-v0:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
