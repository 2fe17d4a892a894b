"""rds-gym: Reshaped Dynamical Systems (Saveriano & Lee, IROS 2018) and a robot-arm benchmark."""

__version__ = "0.1.0"

from rds_gym import envs as envs  # registers the environments
