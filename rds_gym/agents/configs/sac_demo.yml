# SAC with the demonstrations in its replay buffer (RLPD-style symmetric sampling: half of every batch
# from the teacher's demonstration transitions, half online). The teacher rollouts (3 demos x 8, DART
# noise 0.2 on all but the first) are environment steps and count in the budget. As sac.yml otherwise;
# learning_starts is lower because the demonstration half of each batch is there from step 0.
# The entries are rl-baselines3-zoo format (the zoo reads this file as it is and trains plain SAC from
# them); the demonstration settings are rds-gym's own and live in the top-level `rds_gym_demo` table
# (keyed the same way), which the zoo never reads.
default: &sacdemo
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 1000
  tau: 0.02
  gamma: 0.99
  train_freq: 4
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"

rds_gym/LasaDraw-v0:
  <<: *sacdemo
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

rds_gym/JointReshape-v0:
  <<: *sacdemo

# rds-gym's demonstration transitions (rds_gym.agents.sac.DEMO_DEFAULTS fills what is not given).
rds_gym_demo:
  default:
    rollouts_per_demo: 8
    action_noise: 0.2
    tracking_gain: 5.0
    demo_fraction: 0.5
