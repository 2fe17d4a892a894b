# Residual PPO on the fitted Linear+RDS agent of the bench's Linear+RDS row (same method, settings and
# training demonstrations 0-2): a_env = clip(b(x, s) + authority * a_res, -1, 1), b the DS agent's own
# action, authority 0.25 of the speed limit (rds_gym.agents.wrappers.AUTHORITY: why, there). The policy
# starts with a zero action mean (rds_gym.agents.rds_residual), so its first rollouts are Linear+RDS's.
# Every other setting is ppo.yml's (the LasaDraw entry is the searched trial, its potential shaping
# included): the residual agent inherits its base learner's settings; tests/test_rds_residual.py checks
# that they agree.
rds_gym/LasaDraw-v0:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 32
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.92
  ent_coef: !!float 3.198837059271164e-05
  learning_rate: !!float 0.00014649116768164285
  clip_range: 0.1
  max_grad_norm: 0.5
  vf_coef: 0.7676966603538833
  use_sde: false
  policy_kwargs: "dict(log_std_init=0.05712338431260874, net_arch=dict(pi=[256, 256], vf=[256, 256]))"
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # The learned agents' observation: the time-aligned training reference (the training demonstration
    # nearest the start, never the scored one) now and 5, 10, 20 control steps ahead. The base DS reads
    # only the position and keeps its own clock, as when it acts alone.
    reference_offsets: [0, 5, 10, 20]
  env_wrapper:
    - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 1.0, distance_scale: 10.0}
    - rds_gym.agents.wrappers.RDSResidualAction: {method: "Linear+RDS", authority: 0.25}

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
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs:
    start_noise: 0.0
    reference_offsets: [0, 5, 10, 20]  # the training reference, as ppo.yml's JointReshape entry
  env_wrapper:
    - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.99, weight: 1.0, distance_scale: 0.1}
    - rds_gym.agents.wrappers.RDSResidualAction: {method: "Linear+RDS", authority: 0.25}
