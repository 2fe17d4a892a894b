# Behaviour cloning from the training demonstrations alone (0 environment steps): rds_gym.agents.bc_demos.
# The policy is PPO's MlpPolicy (so it saves and loads like every learned agent); no PPO step is taken.
# The entries are rl-baselines3-zoo format (the zoo reads this file as it is and would train plain PPO
# from them); the behaviour-cloning settings are rds-gym's own and live in the top-level `rds_gym_bc`
# table (keyed the same way), which the zoo never reads. Noise levels from DART's (Laskey et al. 2017)
# action noise 0.2 (20 mm/s) under the teacher's tracking gain 5 /s: the closed-loop position deviation
# it causes is 20 * sqrt(0.025 / (2 * 5)) = 1 mm.
default: &bc
  n_envs: 1
  n_timesteps: 1
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[256, 256], vf=[64, 64]))"

rds_gym/LasaDraw-v0:
  <<: *bc
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

# rds-gym's behaviour cloning (rds_gym.agents.bc_demos.BC_DEMO_DEFAULTS fills what is not given).
rds_gym_bc:
  default:
    noisy_copies: 8
    position_noise: 1.0
    velocity_noise: 20.0
    tracking_gain: 5.0
    tail_s: 1.0
    epochs: 200
    batch_size: 256
    learning_rate: !!float 1e-3
