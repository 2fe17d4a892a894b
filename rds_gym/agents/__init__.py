"""Agents for the rds_gym environments: the DS agent and the learned PPO baselines."""
