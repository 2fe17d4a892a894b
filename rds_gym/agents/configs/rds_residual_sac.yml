# Residual SAC on the fitted Linear+RDS agent of the bench's Linear+RDS row (same method, settings and
# training demonstrations 0-2): a_env = clip(b(x, s) + authority * a_res, -1, 1), b the DS agent's own
# action, authority 0.25 of the speed limit (rds_gym.agents.wrappers.AUTHORITY: why, there). The actor
# starts with a zero mean layer (rds_gym.agents.rds_residual), so its deterministic action tanh(mean)
# is zero and its first evaluation is Linear+RDS's; the warm-up's random actions and the entropy term
# explore as in sac.yml. Every other setting is sac.yml's (SAC is not searched yet): the residual agent
# inherits its base learner's settings; tests/test_rds_residual.py checks that they agree.
default: &rdsressac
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
    - rds_gym.agents.wrappers.RDSResidualAction: {method: "Linear+RDS", authority: 0.25}

rds_gym/LasaDraw-v0:
  <<: *rdsressac
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # The learned agents' observation: the time-aligned training reference (the training demonstration
    # nearest the start, never the scored one) now and 5, 10, 20 control steps ahead. The base DS reads
    # only the position and keeps its own clock, as when it acts alone.
    reference_offsets: [0, 5, 10, 20]

rds_gym/JointReshape-v0:
  <<: *rdsressac
  env_kwargs:
    start_noise: 0.0
    reference_offsets: [0, 5, 10, 20]  # the training reference, as sac.yml's JointReshape entry
