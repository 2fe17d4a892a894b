"""A plain stable-baselines3 PPO trained from the training starts, scored on the skill track."""
import gymnasium as gym
from stable_baselines3 import PPO
import rds_gym  # noqa: F401  (registers the environments)
from rds_gym.bench import score_agent

env = gym.make("rds_gym/LasaDraw-v0", shape="Sshape", demos=[0, 1, 2])  # resets draw the 3 training starts
model = PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=0).learn(256)  # 256 steps: the wiring only
print(score_agent(model, "Sshape", name="ppo-256-steps", quick=True).markdown())
