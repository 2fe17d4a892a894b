"""A proportional controller on the training demonstrations' reference, scored on the skill track."""
import numpy as np
from rds_gym.bench import score_agent

class Proportional:
    k = 4  # look k control steps (0.1 s) ahead on the reference built from the training demonstrations
    observation_kwargs = {"reference_offsets": [k], "reference_source": "training"}
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        ahead = obs[..., 5:7]  # r_{k+4} - x [mm], after x, y, vx, vy, phase in rds_gym/LasaDraw-v0's obs
        return np.clip(ahead / (self.k * 0.025 * 100.0), -1, 1), state  # reach it in k steps: 25 ms, 100 mm/s

print(score_agent(Proportional(), "Sshape", name="proportional", quick=True).markdown())
