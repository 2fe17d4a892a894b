# Behaviour cloning from the training demonstrations alone (0 environment steps): rds_gym.agents.bc.
# Noise levels from DART's (Laskey et al. 2017) action noise 0.2 (20 mm/s) under the teacher's tracking
# gain 5 /s: the closed-loop position deviation it causes is 20 * sqrt(0.025 / (2 * 5)) = 1 mm.
default:
  noisy_copies: 8
  position_noise: 1.0
  velocity_noise: 20.0
  tracking_gain: 5.0
  tail_s: 1.0
  net_arch: [256, 256]
  activation: ReLU
  epochs: 200
  batch_size: 256
  learning_rate: !!float 1e-3
