# PPO warm-started by behaviour cloning on the first 3 demonstrations (see rds_gym.agents.bc_ppo).
# The entries keyed by environment id are rl-baselines3-zoo format (the zoo reads this file as it is
# and trains plain PPO from them); the behaviour-cloning settings are rds-gym's own and live in the
# top-level `rds_gym_bc` table (keyed the same way), which the zoo never reads.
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
  # A fine-tune that keeps the cloned policy (issue 12: "a demonstration-driven RL row that does not
  # lose the cloned policy"): a small step (lr 3e-5), a tight clip (0.1) and PPO's KL early stop
  # (target_kl 0.01) bound how far one update moves the policy from the one it starts from.
  learning_rate: !!float 3e-5
  clip_range: 0.1
  target_kl: 0.01
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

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
  learning_rate: !!float 1e-4
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# rds-gym's behaviour cloning before PPO (rds_gym.agents.bc.BC_DEFAULTS fills what is not given).
rds_gym_bc:
  rds_gym/LasaDraw-v0:
    rollouts_per_demo: 8
    action_noise: 0.2
    tracking_gain: 5.0
    epochs: 200
    batch_size: 256
    learning_rate: !!float 1e-3
    value_warmup_steps: 20000
  rds_gym/JointReshape-v0:
    rollouts_per_demo: 8
    action_noise: 0.2
    tracking_gain: 5.0
    epochs: 200
    value_warmup_steps: 20000

# The bc-ppo-kl variant reads this same file (its PPO settings and behaviour cloning are bc-ppo's) and
# adds a KL anchor to the cloned policy: beta · KL(pi || pi_BC) in PPO's loss (rds_gym.agents.kl_anchor).
# beta = 1 prices a nat of divergence like one standard deviation of (normalised) advantage; fixed
# before any run (rds_gym.agents.bc_ppo.ANCHOR_DEFAULTS). bc-ppo itself never reads this table.
rds_gym_anchor:
  default:
    beta: 1.0
