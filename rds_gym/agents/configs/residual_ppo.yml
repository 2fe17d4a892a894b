# Residual PPO on the base DS xdot = -3 (x - goal): a_env = clip(f(x)/max_speed + scale * a_res, -1, 1).
# rl-baselines3-zoo format (env_wrapper with kwargs). The base command is clipped to the action box and
# the correction has scale 1, so the policy can stop or reverse any command (issue 12); PPO's settings
# are ppo.yml's.
rds_gym/LasaDraw-v0:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]
  env_wrapper:
    - rds_gym.agents.wrappers.ResidualDSAction:
        gain: 3.0
        scale: 1.0
        clip_base: true

rds_gym/JointReshape-v0:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_wrapper:
    - rds_gym.agents.wrappers.ResidualDSAction:
        gain: 3.0
        scale: 1.0
        clip_base: true
