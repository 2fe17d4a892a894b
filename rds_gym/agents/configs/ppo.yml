# PPO from scratch (stable-baselines3), rl-baselines3-zoo format: keyed by environment id.
# Train with `rds-gym train ppo --shape Sshape --timesteps 1000000` or with rl-baselines3-zoo:
#   rds-gym zoo --algo ppo --env rds_gym/LasaDraw-v0 --conf-file rds_gym/agents/configs/ppo.yml \
#       --env-kwargs shape:"'Sshape'" -n 1000000 -f logs
# (rl_zoo3.train's arguments; its own --env-kwargs would replace the env_kwargs below, rds-gym zoo
# merges them). The LasaDraw entry's hyper-parameters are the best
# complete trial (12, objective 2.043 against the former base's 2.494) of the search's study v2
# (results/bench/tuning/ppo_search_v2.md), as printed by
# `python -m rds_gym.agents.search best --agent ppo --version 2` (tests/test_baselines.py checks they agree); the former
# base (64 x 64, lr 3e-4, clip 0.2, log_std_init -1) was the study's first trial and is its trial 2.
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
    # What the DS agents are given, as an observation: the time-aligned reference now and 5, 10, 20
    # control steps ahead, relative to the position (rds_gym.envs.OBSERVATION_KWARGS; every
    # evaluation environment is made with it too).
    reference_offsets: [0, 5, 10, 20]
  # Training only (evaluation uses the plain env): potential-based shaping on the goal distance
  # (Ng et al. 1999: the optimal policies are unchanged; its gamma is the learner's).
  # The environment's reward charges the whole reference since the reward fix, so the former
  # ReferenceCompletion wrapper adds nothing and is gone.
  env_wrapper:
    - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 1.0, distance_scale: 10.0}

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
    # The skill track's information, as on LasaDraw: the time-aligned training reference (the training
    # demonstration nearest the start, never the scored one) now and 5, 10, 20 control steps ahead.
    reference_offsets: [0, 5, 10, 20]
  # The former LASA base (before its search) carried over, its distance scale as 10 of the task's former
  # goal tolerance (10 x 0.01 rad; the tolerance is 0.27 rad since the task's redesign, where
  # log_std_init = -1 here sets it); not tuned here.
  env_wrapper:
    - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.99, weight: 1.0, distance_scale: 0.1}
