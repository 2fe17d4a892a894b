"""Reference agents: the floor and the ceiling every score is placed between.

A comparison means little without knowing what doing nothing scores and what following the answer
scores. These three agents learn nothing and have nothing to tune:

``zero``
    action 0 at every step: the arm stands still at its start.
``base-ds``
    the given stable system, unreshaped: ``xdot = -gain (x - goal)`` with Linear+RDS's gain (the
    task's ``ds_gain`` where it prescribes one), executed like every DS agent. Reshaping is judged by
    how far it moves a score from this **floor**.
``tracker``
    a scripted controller that observes the very demonstration it is scored against
    (``reference_source="scored"``, the point one step ahead) and commands the velocity that reaches
    it in one control step: ``a = clip(γ (r_{k+1} - x) / (dt · max_speed), -1, 1)`` with ``γ = 1``
    (deadbeat) except where the task's arm cannot take a one-step correction without ringing
    (:data:`TRACKER_GAINS`: joint reshaping, ``γ = 1/4``). It is the
    **ceiling**, what any agent could reach by knowing the answer; the skill track lets it in only
    in that role (``bench_role = "ceiling"``), never as a contender.

All three follow stable-baselines3's ``predict`` contract, so ``evaluate_policy`` and the bench run
them as they run any agent.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.envs.tasks.observation import ObservationLayout

__all__ = ["REFERENCE_AGENTS", "ZeroAgent", "TrackerAgent", "base_ds_agent", "make_reference_agent"]


class _SpecPolicy:
    """Shared ``predict`` checks of the scripted agents: observation rows of the spec's width."""

    bench_role: str | None = None
    observation_kwargs: dict[str, Any] = {}
    demonstration_means = "none"
    """A reference point learns nothing from a demonstration handed over (:meth:`with_demonstration`)."""

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.method = self.name

    name = ""

    @property
    def layout(self) -> ObservationLayout:
        """The layout of the observations it acts on: the task's, with its own reference offsets."""
        offsets = tuple(self.observation_kwargs.get("reference_offsets") or ())
        return ObservationLayout(int(self.spec.dim), offsets)

    @property
    def n_obs(self) -> int:
        return self.layout.size

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """Actions for ``(n_envs, obs_dim)`` observations (or one ``(obs_dim,)``); no state is kept."""
        obs = validation.finite_array("observation", observation)
        single = obs.ndim == 1
        obs2 = obs[None, :] if single else obs
        if obs2.ndim != 2 or obs2.shape[1] != self.n_obs:
            raise ValueError(
                f"{self.name}: observation must have shape ({self.n_obs},) or (N, {self.n_obs}), "
                f"got {obs.shape}"
            )
        actions = np.clip(self._act(obs2), -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None

    def _act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def with_demonstration(self, demo: Any) -> Any:
        """This agent, unchanged: the floors and the ceiling are the same on every track (the tracker
        already observes the scored demonstration)."""
        return self


class ZeroAgent(_SpecPolicy):
    """Action 0 at every step (stands still)."""

    name = "zero"

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], int(self.spec.dim)))


def _tracker_gains() -> dict[str, float]:
    from rds_gym.envs.tasks.joint_reshape import TRACKER_GAIN

    return {"joint_reshape": TRACKER_GAIN}


TRACKER_GAINS: dict[str, float] = _tracker_gains()
"""Task name → the fraction ``γ`` of the one-step correction the tracker commands (1 for a task not
named): the joint arm answers a set-point change over about one control step (its base joint rings),
so the deadbeat correction oscillates there (see ``rds_gym.envs.tasks.joint_reshape.TRACKER_GAIN``)."""


class TrackerAgent(_SpecPolicy):
    """Commands ``γ`` times the velocity that reaches the scored demonstration's next point in one
    step (the ceiling; it observes ``r_{k+1} - x`` of the scored demonstration; ``γ`` from
    :data:`TRACKER_GAINS`, 1 on LASA)."""

    name = "tracker"
    bench_role = "ceiling"
    observation_kwargs = {"reference_source": "scored", "reference_offsets": [1]}

    def __init__(self, spec: Any) -> None:
        super().__init__(spec)
        self.gain = TRACKER_GAINS.get(str(spec.task), 1.0)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        ahead = obs[:, self.layout.reference_point(0)]  # r_{k+1} - x, in task units
        if self.gain != 1.0:
            ahead = self.gain * ahead
        return ahead / (float(self.spec.control_dt) * float(self.spec.max_speed))


def base_ds_agent(spec: Any) -> Any:
    """The unreshaped base system ``xdot = -gain (x - goal)`` as a DS agent (the floor)."""
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.catalogue import get_method
    from rds_gym.ds.linear import LinearDS

    gain = spec.ds_gain if spec.ds_gain is not None else get_method("Linear+RDS").defaults["gain"]
    agent = DSAgent(LinearDS(gain, goal=spec.goal), spec, method="base-ds")
    agent.demonstration_means = "none"  # the floor: never reshaped, on any track
    return agent


REFERENCE_AGENTS: dict[str, Any] = {"zero": ZeroAgent, "base-ds": base_ds_agent, "tracker": TrackerAgent}
"""Name → constructor taking the environment's :class:`~rds_gym.envs.spec.TaskSpec`."""


def make_reference_agent(name: str, spec: Any) -> Any:
    """The reference agent ``name`` (one of :data:`REFERENCE_AGENTS`) for the task ``spec``."""
    return REFERENCE_AGENTS[validation.choice("reference agent", name, tuple(REFERENCE_AGENTS))](spec)
