# The base each tuning trial's `config` overrides (top-level keys): the provisional LasaDraw configs
# of rds_gym/agents/configs/<variant>.yml as they were when round 1 ran (commit 5025854). Frozen, so
# that the tuning log stays reproducible when the recommended configs change.
# Not a config file to train from (neither rl-baselines3-zoo nor `rds-gym train` reads it): its
# entries are keyed by variant name, not environment id, and bc-ppo's `bc` section sits inside its entry.

ppo:
  n_envs: 4
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 0.0003
  clip_range: 0.2
  policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0

bc-ppo:
  n_envs: 4
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 0.0001
  clip_range: 0.2
  policy_kwargs: dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
  bc: {rollouts_per_demo: 8, action_noise: 0.2, tracking_gain: 5.0, epochs: 200, batch_size: 256, learning_rate: 0.001,
    value_warmup_steps: 20000}

residual-ppo:
  n_envs: 4
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 0.0003
  clip_range: 0.2
  policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
  env_wrapper:
  - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 0.5}
