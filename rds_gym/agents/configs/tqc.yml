# TQC from scratch (sb3-contrib 2.9.2: pip install 'rds-gym[baselines]'), zoo format, `default` entry.
# As sac.yml (same sizing: 64 x 64 networks, train_freq / gradient_steps / batch), with zoo's TQC critics
# cut to what the budget allows on 2 cores: 2 critics x 25 quantiles, the top 2 per net dropped (zoo: 5 x
# 25, 2).
default: &tqc
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  tau: 0.02
  gamma: 0.99
  train_freq: 4
  gradient_steps: 2
  ent_coef: 'auto'
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25)"

rds_gym/LasaDraw-v0:
  <<: *tqc
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

rds_gym/JointReshape-v0:
  <<: *tqc
