# Residual SAC on the base DS xdot = -3 (x - goal), clipped to the action box first, and a correction of
# scale 1 (one full max_speed per axis: enough to stop or reverse any clipped base command):
#   a_env = clip(clip(f(x) / max_speed, -1, 1) + 1.0 * a_res, -1, 1).
# As sac.yml otherwise. With a_res = 0 the policy is the bare DS, which reaches the goal.
default: &ressac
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
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_wrapper:
    - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 1.0, clip_base: true}

rds_gym/LasaDraw-v0:
  <<: *ressac
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

rds_gym/JointReshape-v0:
  <<: *ressac
