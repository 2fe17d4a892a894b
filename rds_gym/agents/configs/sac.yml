# SAC from scratch (stable-baselines3), rl-baselines3-zoo format: keyed by environment id, else `default`.
# Train with rds_gym.agents.sac.train("sac", ...). Observations normalised (VecNormalize, obs only).
# Sizing for a 2-core machine (torch 1 thread): benchmarks/bench_learners.py --agents sac --settings sweep;
# the measured ratios are in results/bench/baselines_notes.md. Networks of 64 x 64, as PPO's here (the
# same function class for the same observation; zoo's 256 x 256 costs 2.4-2.7x more per update on this
# machine, measured by that sweep). zoo's PyBullet SAC defaults otherwise (lr 7.3e-4, tau 0.02, batch
# 256, auto entropy), gamma 0.99 as for the other learned agents. No training-only reward terms: since
# the reward fix the plain reward charges the whole reference.
default: &sac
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

rds_gym/LasaDraw-v0:
  <<: *sac
  env_kwargs:
    demos: [0, 1, 2]
    start_noise: 0.0
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]

rds_gym/JointReshape-v0:
  <<: *sac
  env_kwargs:
    start_noise: 0.0
    # The skill track's information, as on LasaDraw (the training reference nearest the start).
    reference_offsets: [0, 5, 10, 20]
