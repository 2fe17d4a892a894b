# Tuning trials of the PPO baselines, run by `python -m rds_gym.agents.tuning run` (in this order).
# `config` overrides top-level keys of rds_gym/agents/configs/<variant>.yml (as it was when the trial ran:
# the resolved hyper-parameters are also saved in runs/tuning/<name>/config.json).
# Not a config file to train from (neither rl-baselines3-zoo nor `rds-gym train` reads it): a list of
# trials, each naming a variant whose config file it overrides.

# --- round 1: Sshape, plain PPO from scratch -------------------------------------------------------
- name: ppo-zoo-sshape
  variant: ppo
  shape: Sshape
  timesteps: 200000
  note: "the issue author's zoo set-up (gamma 0.99, log_std 0, 64x64)"
  config:
    gamma: 0.99
    policy_kwargs: "dict(log_std_init=0.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

- name: ppo-g995-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "gamma 0.995 (horizon 200 steps), log_std -1"
  config:
    gamma: 0.995

- name: ppo-g995-pot1-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "+ potential shaping on the goal distance, 1 per 10 mm"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

- name: residual-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "residual on xdot = -3x, scale 0.5, gamma 0.995"

- name: bc-sshape
  variant: bc-ppo
  shape: Sshape
  timesteps: 300000
  note: "BC (8 rollouts/demo, DART noise 0.2), frozen obs scaling, 20k value warm-up, lr 1e-4, log_std -2"

- name: ppo-g999-pot1-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "gamma 0.999 (horizon 1000) + distance shaping"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 1.0, distance_scale: 10.0}

# --- round 2: goal-distance shaping reaches the goal (straight line, SEA ~ the bare DS's); add a
# potential on the distance to the time-aligned reference point to pull the path onto the shape
- name: ppo-g995-pot1-track1-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "+ reference-tracking potential, 1 per 10 mm"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 1.0}

- name: ppo-g995-pot1-track3-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "+ reference-tracking potential, 3 per 10 mm"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 3.0}

# --- round 2, residual: with scale 0.5 on the unclipped DS (up to 1.8 far from the goal) the
# correction cannot turn the command around, and SEA stayed at the bare DS's; clip the DS first,
# let the correction reach any action (scale 1 / 2) and add the tracking potential
- name: residual-s1-clip-track1-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "residual scale 1, DS clipped first, + goal and tracking potentials (1 per 10 mm each)"
  config:
    env_wrapper:
      - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 1.0, clip_base: true}
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 1.0}

- name: residual-s2-clip-track1-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "residual scale 2 (can reverse a saturated DS command), DS clipped first, + potentials"
  config:
    env_wrapper:
      - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 2.0, clip_base: true}
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 1.0}

# --- round 3: the reward's loophole. Every goal-reaching PPO so far dashes straight to the goal in
# ~17 steps: the env stops scoring at the goal, so the rest of the reference is never charged
# (return +8.6 vs +9.6 for tracking; with gamma < ~0.999 dashing is optimal). ReferenceCompletion
# (training only) charges the unscored rest of the reference on reaching the goal.
- name: ppo-c-g995-pot1-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "+ ReferenceCompletion, goal potential"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

- name: bc-c-sshape
  variant: bc-ppo
  shape: Sshape
  timesteps: 300000
  note: "bc-ppo + ReferenceCompletion"
  config:
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion

- name: ppo-c-g995-pot1-track1-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "+ ReferenceCompletion, goal and tracking potentials"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 1.0}

- name: residual-c-s1-clip-track1-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "residual scale 1, DS clipped first, + ReferenceCompletion, goal and tracking potentials"
  config:
    env_wrapper:
      - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 1.0, clip_base: true}
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0, tracking_weight: 1.0}

# --- round 4: the discount. Starting from BC, PPO *lowers* its own (charged) training return, from
# +8.1 to -0.3 for the stochastic policy, shortening episodes from ~178 to ~120 steps. At the BC
# policy, moving faster along the demonstrated curve brings the +10 bonus earlier (first order in the
# time saved, ~(1 - gamma) * 10 per step) while the time-aligned area grows only to second order; so
# the discounted optimum is faster than the demonstration. Move gamma towards 1.
- name: bc-c-g999-sshape
  variant: bc-ppo
  shape: Sshape
  timesteps: 300000
  note: "bc-ppo + ReferenceCompletion, gamma 0.999"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion

- name: bc-c-g1-sshape
  variant: bc-ppo
  shape: Sshape
  timesteps: 300000
  note: "bc-ppo + ReferenceCompletion, gamma 1 (episodes end within 700 steps; phase observed)"
  config:
    gamma: 1.0
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion

- name: ppo-c-g999-track2-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "ppo + ReferenceCompletion, gamma 0.999, tracking potential only (2 per 10 mm)"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 0.0, distance_scale: 10.0, tracking_weight: 2.0}

- name: residual-c-s1-clip-g999-track2-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "residual scale 1, DS clipped, + ReferenceCompletion, gamma 0.999, tracking potential only"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 1.0, clip_base: true}
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 0.0, distance_scale: 10.0, tracking_weight: 2.0}

# --- round 5: gamma 0.999 only delays the collapse (the stochastic training return of the final
# policy: -16.8, BC's: +8.2, so PPO is worsening its own objective: an optimisation failure, not the
# reward). Small, KL-limited steps on bigger rollouts.
- name: bc-c-g999-kl-sshape
  variant: bc-ppo
  shape: Sshape
  timesteps: 300000
  note: "bc-ppo + ReferenceCompletion, gamma 0.999, lr 3e-5, n_steps 1024 (4096/update), clip 0.1, target_kl 0.01"
  config:
    gamma: 0.999
    learning_rate: !!float 3e-5
    n_steps: 1024
    clip_range: 0.1
    target_kl: 0.01
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion

# --- other shapes, with the set-up that reaches the goal on Sshape (ppo-c-g995-pot1-sshape)
- name: ppo-c-g995-pot1-angle
  variant: ppo
  shape: Angle
  timesteps: 300000
  note: "as ppo-c-g995-pot1-sshape"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

- name: ppo-c-g995-pot1-gshape
  variant: ppo
  shape: GShape
  timesteps: 300000
  note: "as ppo-c-g995-pot1-sshape"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

- name: ppo-c-g995-pot1-snake
  variant: ppo
  shape: Snake
  timesteps: 300000
  note: "as ppo-c-g995-pot1-sshape"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

# --- round 6: with Phi(terminal) = 0 the tracking potential refunds itself on the last step (+10 for
# a dash at tracking weight 2), rewarding the dash it was meant to discourage; keep the terminal
# state's own potential (PotentialShaping terminal: state)
- name: ppo-c-g999-track2s-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "as ppo-c-g999-track2-sshape, terminal potential = the state's"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 0.0, distance_scale: 10.0, tracking_weight: 2.0, terminal: state}

- name: residual-c-s1-clip-g999-track2s-sshape
  variant: residual-ppo
  shape: Sshape
  timesteps: 300000
  note: "as residual-c-s1-clip-g999-track2-sshape, terminal potential = the state's"
  config:
    gamma: 0.999
    env_wrapper:
      - rds_gym.agents.wrappers.ResidualDSAction: {gain: 3.0, scale: 1.0, clip_base: true}
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.999, weight: 0.0, distance_scale: 10.0, tracking_weight: 2.0, terminal: state}

- name: ppo-c-g995-track2s-sshape
  variant: ppo
  shape: Sshape
  timesteps: 300000
  note: "as ppo-c-g999-track2s-sshape at gamma 0.995"
  config:
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 0.0, distance_scale: 10.0, tracking_weight: 2.0, terminal: state}

# --- round 7: the KL-limited bc-ppo (the only set-up that keeps BC's quality) on the other shapes;
# seed and budget sensitivity of the goal-reaching ppo
- name: bc-c-g999-kl-angle
  variant: bc-ppo
  shape: Angle
  timesteps: 300000
  note: "as bc-c-g999-kl-sshape"
  config: &bckl
    gamma: 0.999
    learning_rate: !!float 3e-5
    n_steps: 1024
    clip_range: 0.1
    target_kl: 0.01
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion

- name: bc-c-g999-kl-gshape
  variant: bc-ppo
  shape: GShape
  timesteps: 300000
  note: "as bc-c-g999-kl-sshape"
  config: *bckl

- name: bc-c-g999-kl-snake
  variant: bc-ppo
  shape: Snake
  timesteps: 300000
  note: "as bc-c-g999-kl-sshape"
  config: *bckl

- name: ppo-c-g995-pot1-sshape-seed1
  variant: ppo
  shape: Sshape
  timesteps: 300000
  seed: 1
  note: "as ppo-c-g995-pot1-sshape, seed 1"
  config: &ppoc
    gamma: 0.995
    env_wrapper:
      - rds_gym.agents.wrappers.ReferenceCompletion
      - rds_gym.agents.wrappers.PotentialShaping: {gamma: 0.995, weight: 1.0, distance_scale: 10.0}

- name: ppo-c-g995-pot1-sshape-1m
  variant: ppo
  shape: Sshape
  timesteps: 1000000
  eval_freq: 100000
  note: "as ppo-c-g995-pot1-sshape, 1M steps"
  config: *ppoc
