# Behaviour cloning from the training demonstrations alone (0 environment steps): rds_gym.agents.bc_demos.
# The policy is PPO's MlpPolicy (so it saves and loads like every learned agent); no PPO step is taken.
# The entries are rl-baselines3-zoo format (the zoo reads this file as it is and would train plain PPO
# from them); the behaviour-cloning settings are rds-gym's own and live in the top-level `rds_gym_bc`
# table (keyed the same way), which the zoo never reads. The base the search started from: noise levels
# from DART's (Laskey et al. 2017) action noise 0.2 (20 mm/s) under the teacher's tracking gain 5 /s, the
# closed-loop position deviation it causes being 20 * sqrt(0.025 / (2 * 5)) = 1 mm; 8 noisy copies, 200
# epochs, batch 256, learning rate 1e-3. The `rds_gym_bc` values below are the best trial (8) of the
# search on the tuning shapes (study bc-lasa-v4, results/bench/tuning/bc_search_v4.md; objective 1.669
# against the base's 1.704): `python -m rds_gym.agents.search best --agent bc --version 4` prints them.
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

# JointReshape observes what its registered environment observes ([q, qdot, phase]; no reference points),
# as every other learned agent's JointReshape entry.
rds_gym/JointReshape-v0:
  <<: *bc

# rds-gym's behaviour cloning (rds_gym.agents.bc_demos.BC_DEMO_DEFAULTS, the search's base, fills what
# is not given): search study bc-lasa-v4's best trial. Units: position_noise and velocity_noise are in
# LasaDraw's mm and mm/s at its top speed max_speed = 100 mm/s; every task applies them scaled by its
# max_speed / (100 mm/s) (rds_gym.agents.bc_demos.task_noise: x 1 on LasaDraw, x 0.02 on JointReshape,
# 2 rad/s: 0.035 rad and 0.53 rad/s). tracking_gain (/s) and tail_s (s) mean the same in every task.
rds_gym_bc:
  default:
    noisy_copies: 8
    position_noise: 1.7747286269912523
    velocity_noise: 26.469534259765343
    tracking_gain: 11.328005639579798
    tail_s: 1.0
    epochs: 200
    batch_size: 128
    learning_rate: 0.0012906136568323183
