"""Tasks: what the arm should do, the reference it is scored against, the reward and success.

- :mod:`~rds_gym.envs.tasks.base`: :class:`ReferenceTask`, what every task is and does per episode;
- :mod:`~rds_gym.envs.tasks.observation`: :class:`ObservationLayout`, where each part of an observation
  sits, how it is built and its bounds (the one home of the layout);
- :mod:`~rds_gym.envs.tasks.scoring`: :func:`aligned_reference`, :class:`RewardConfig`,
  :class:`ReferenceScore` (the reward from :func:`rds_gym.metrics.segment_areas`);
- :mod:`~rds_gym.envs.tasks.probes`: scripted plans (the tracer and degenerate policies) that probe
  whether the reward defines the task (``rds-gym reward-probes``);
- :mod:`~rds_gym.envs.tasks.lasa_draw`, :mod:`~rds_gym.envs.tasks.joint_reshape`: the two tasks.

A task works in its own units (dataset millimetres for LASA drawing, radians for joint reshaping).
"""

from rds_gym.envs.tasks.base import ReferenceTask
from rds_gym.envs.tasks.observation import ObservationLayout
from rds_gym.envs.tasks.scoring import ReferenceScore, RewardConfig, aligned_reference

__all__ = ["ObservationLayout", "ReferenceScore", "ReferenceTask", "RewardConfig", "aligned_reference"]
