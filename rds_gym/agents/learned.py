"""A trained learned baseline as an agent: SB3 model + observation normalisation (+ residual map).

:class:`LearnedAgent` acts through stable-baselines3's ``predict`` contract, checked once here:
observations must be ``(n_obs,)`` or ``(N, n_obs)`` for the environment it was trained on (another
environment's observations are refused by shape), ``episode_start`` ``None`` or one boolean per
row, ``state`` ``None`` (the policies are feed-forward; an RDS residual agent passes its base DS's
clock as the state, as SB3 passes a recurrent policy's). :meth:`LearnedAgent.save` writes the
directory layout of :mod:`rds_gym.agents.files` atomically; :meth:`LearnedAgent.load` reads it
without executing anything from it (and reads the first layout, with ``vecnormalize.pkl``, through
the restricted unpickler).
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.agents.files import (
    AgentFileError,
    ObsNormalization,
    box_from_json,
    box_to_json,
    load_sb3_model,
    read_vecnormalize_pickle,
    write_files,
)
from rds_gym.envs import registered_env_id

__all__ = ["FORMAT_VERSION", "LearnedAgent", "json_default"]

FORMAT_VERSION = 2
"""Version of the saved agent directory: 2 = ``agent.json`` + ``model.zip`` + ``normalization.npz``
(1 had ``vecnormalize.pkl``, still read safely)."""

AGENT_FILE = "agent.json"
MODEL_FILE = "model.zip"
NORM_FILE = "normalization.npz"
LEGACY_NORM_FILE = "vecnormalize.pkl"
RESIDUAL_BASE_FILE = "residual_base.npz"
"""The RDS residual agents' fitted base (:data:`rds_gym.agents.wrappers.RDSResidualMap.FILE`)."""
_MAX_META_BYTES = 4 * 1024 * 1024


def json_default(value: Any) -> Any:
    """JSON for numpy scalars / arrays; ``repr`` for anything else (schedules, classes)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if hasattr(value, "initial") and type(value).__name__ == "LinearSchedule":
        return f"lin_{value.initial}"
    return repr(value)


class LearnedAgent:
    """A trained learned baseline.

    Parameters
    ----------
    model : the SB3 model (its policy acts on normalised observations).
    normalizer : the observation statistics (:class:`~rds_gym.agents.files.ObsNormalization`), or ``None``.
    meta : what ``agent.json`` records (``env_id``, ``shape``, ``variant``, ``seed``, ``env_kwargs``, ...).
    residual : for residual agents, the :class:`~rds_gym.agents.wrappers.ResidualMap` composing actions.
    """

    def __init__(
        self,
        model: Any,
        normalizer: ObsNormalization | Any | None,
        meta: dict[str, Any],
        residual: Any = None,
    ) -> None:
        if normalizer is not None and not isinstance(normalizer, ObsNormalization):
            normalizer = ObsNormalization.from_vecnormalize(normalizer)  # a live VecNormalize
        self.model = model
        self.normalizer: ObsNormalization | None = normalizer
        self.meta = meta
        self.residual = residual
        shape = model.observation_space.shape
        self.n_obs = int(np.prod(shape)) if shape else 0

    # -- identity -------------------------------------------------------------------------------------
    @property
    def obs_normalizer(self) -> ObsNormalization | None:
        """The former name of :attr:`normalizer`."""
        return self.normalizer

    @property
    def env_id(self) -> str:
        return str(self.meta["env_id"])

    @property
    def shape(self) -> str | None:
        return self.meta.get("shape")

    @property
    def variant(self) -> str:
        return str(self.meta["variant"])

    @property
    def observation_kwargs(self) -> dict[str, Any]:
        """The environment arguments this agent's observations need (``reference_offsets``, ...):
        every evaluation environment is made with them (:data:`rds_gym.envs.OBSERVATION_KWARGS`)."""
        from rds_gym.envs import observation_kwargs

        return observation_kwargs(self.meta.get("env_kwargs"))

    @property
    def seed(self) -> int:
        return int(self.meta.get("seed", 0))

    # -- a new demonstration ----------------------------------------------------------------------------
    @property
    def demonstration_means(self) -> str:
        """How :meth:`with_demonstration` takes a new demonstration: ``"refit"`` (behaviour cloning:
        its data plus the demonstration) or ``"observation"`` (an agent whose observation holds a
        reference sees the demonstration there, zero-shot, when its environment's reference is it;
        nothing of the agent changes)."""
        return "refit" if self.variant == "bc" else "observation"

    def with_demonstration(self, demo: Any) -> LearnedAgent:
        """This agent handed ``demo`` (a :class:`~rds_gym.data.Demonstration`): for ``bc`` a refitted copy
        (:func:`rds_gym.agents.bc_demos.refit_with_demonstration`; this agent is left unchanged), for the
        others this agent itself (:attr:`demonstration_means`)."""
        if self.demonstration_means == "refit":
            from rds_gym.agents.bc_demos import refit_with_demonstration

            return refit_with_demonstration(self, demo)  # type: ignore[no-any-return]
        return self

    def check_compatible(self, env_id: str, shape: str | None) -> None:
        """Raise ``ValueError`` unless this agent was trained on ``env_id`` (and ``shape``)."""
        if env_id != self.env_id or shape != self.shape:
            raise ValueError(
                f"this {self.variant} agent was trained on {self.env_id} shape={self.shape!r}; "
                f"it cannot act in {env_id} shape={shape!r}"
            )

    # -- the SB3 predict contract -----------------------------------------------------------------------
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Environment actions for one observation ``(n_obs,)`` or a batch ``(N, n_obs)``.

        Returns ``(actions, state)``: ``(dim,)`` or ``(N, dim)`` float32 in ``[-1, 1]`` (for residual
        agents the DS command plus the learned correction, clipped) and ``None``, or, for agents whose
        base DS has a state (the RDS residual agents: its clock), that state to pass back with the next
        observation, as stable-baselines3 passes a recurrent policy's. Misuse raises ``ValueError`` /
        ``TypeError`` naming the argument: a wrong observation shape (another environment's), NaN,
        an ``episode_start`` that is not one boolean per row, a non-``None`` ``state`` for a
        stateless agent.
        """
        obs = self._checked_observation(observation)
        n = 1 if obs.ndim == 1 else obs.shape[0]
        stateful = bool(getattr(self.residual, "stateful", False))
        if state is not None and not stateful:
            raise ValueError(f"state must be None (the {self.variant} policy has no recurrent state)")
        if episode_start is not None:
            starts = np.asarray(episode_start)
            if starts.dtype.kind not in "bi" or starts.size != n:
                raise TypeError(
                    f"episode_start must be None or {n} booleans (one per observation row), "
                    f"got {episode_start!r}"
                )
        if not isinstance(deterministic, (bool, np.bool_)):
            raise TypeError(f"deterministic must be a bool, got {deterministic!r}")
        net_obs = self._network_input(obs)
        action = self._policy_action(net_obs, bool(deterministic))
        new_state = None
        if stateful:
            action, new_state = self.residual.compose(obs, action, state, episode_start)
        elif self.residual is not None:
            action = self.residual(obs, action)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0), new_state

    def action_distribution(self, observation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mean and standard deviation of the policy's Gaussian over actions before clipping, for one
        observation ``(n_obs,)`` or a batch ``(N, n_obs)``: :meth:`predict` acts with the mean clipped to
        ``[-1, 1]``.

        A mean outside the bounds with a deviation too small to reach back inside is a stuck policy:
        every sampled action is clipped to the same bound, so no sample tells PPO's gradient which way to
        move the mean. For on-policy (PPO-family) agents, whose Gaussian is not squashed (``TypeError``
        otherwise); for residual agents it is the correction's distribution.
        """
        import torch

        obs = self._checked_observation(observation)
        policy = self.model.policy
        if getattr(policy, "squash_output", False) or not hasattr(policy, "get_distribution"):
            raise TypeError(
                f"{self.variant}'s policy is squashed (off-policy): no unclipped Gaussian to report"
            )
        if policy.training:
            policy.set_training_mode(False)
        batch = np.asarray(self._network_input(obs), dtype=np.float32).reshape(-1, self.n_obs)
        with torch.no_grad():
            dist = policy.get_distribution(torch.as_tensor(batch, device=policy.device)).distribution
        mean = dist.mean.cpu().numpy()
        std = np.broadcast_to(dist.stddev.cpu().numpy(), mean.shape).copy()
        return (mean[0], std[0]) if obs.ndim == 1 else (mean, std)

    def _network_input(self, obs: np.ndarray) -> np.ndarray:
        """A checked observation as the policy network takes it: normalised if the agent trained so."""
        return obs.astype(np.float32) if self.normalizer is None else self.normalizer.normalize_obs(obs)

    def _checked_observation(self, observation: np.ndarray) -> np.ndarray:
        obs = validation.finite_array("observation", observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.n_obs:
            raise ValueError(
                f"observation must have shape ({self.n_obs},) or (N, {self.n_obs}) for {self.env_id}, "
                f"got {obs.shape}"
            )
        return obs

    def _policy_action(self, net_obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """SB3's ``policy.predict`` for a Box action space, without its per-call overheads (the mode
        switch only when needed): the same network, the same clipping / unscaling."""
        import torch

        policy = self.model.policy
        if policy.training:
            policy.set_training_mode(False)
        batch = net_obs.reshape(-1, self.n_obs)
        with torch.no_grad():
            out = policy._predict(torch.as_tensor(batch, device=policy.device), deterministic=deterministic)
        actions = out.cpu().numpy().reshape((-1, *self.model.action_space.shape))
        space = self.model.action_space
        actions = (
            policy.unscale_action(actions)
            if policy.squash_output
            else np.clip(actions, space.low, space.high)
        )
        return actions[0] if net_obs.ndim == 1 else actions

    # -- files ---------------------------------------------------------------------------------------
    def save(self, directory: str | os.PathLike) -> Path:
        """Write ``agent.json``, ``model.zip`` and ``normalization.npz`` into ``directory`` at once: an
        error while writing (a full disk) leaves a previous agent there intact
        (:func:`rds_gym.agents.files.write_files`)."""
        directory = Path(directory)
        buf = io.BytesIO()
        self.model.save(buf)
        meta = {**self.meta, "format_version": FORMAT_VERSION}
        meta["residual"] = None if self.residual is None else self.residual.to_config()
        meta["normalized"] = self.normalizer is not None
        meta["spaces"] = {
            "observation": box_to_json(self.model.observation_space),
            "action": box_to_json(self.model.action_space),
        }
        files = {MODEL_FILE: buf.getvalue()}
        if self.normalizer is not None:
            files[NORM_FILE] = self.normalizer.to_bytes()
        if self.residual is not None and hasattr(self.residual, "files"):
            files.update(self.residual.files())  # the RDS residual agents' fitted base
        files[AGENT_FILE] = json.dumps(meta, indent=2, default=json_default).encode()
        remove: tuple[str, ...] = (
            (LEGACY_NORM_FILE,) if self.normalizer is not None else (NORM_FILE, LEGACY_NORM_FILE)
        )
        if RESIDUAL_BASE_FILE not in files:
            remove += (RESIDUAL_BASE_FILE,)
        return write_files(directory, files, remove=remove)

    @classmethod
    def load(cls, path: str | os.PathLike, trust: bool = False) -> LearnedAgent:
        """Read an agent saved by :meth:`save` (its directory, or the ``agent.json`` in it).

        Nothing from the files is executed: the SB3 archive's serialised entries are rebuilt from the
        saved config (:func:`~rds_gym.agents.files.load_sb3_model`); an archive holding other pickled
        entries raises :class:`~rds_gym.agents.files.UnsafeAgentError` unless ``trust=True``.
        """
        from rds_gym.agents.variant import get_variant

        path = Path(path)
        directory = path.parent if path.name == AGENT_FILE else path
        meta_file = directory / AGENT_FILE
        if not directory.is_dir():
            if path.is_file() and path.suffix == ".npz":
                raise AgentFileError(f"{path} is a DS agent file, not a learned agent's directory")
            raise FileNotFoundError(
                f"no saved learned agent at {path} (expected a directory with {AGENT_FILE})"
            )
        if not meta_file.exists():
            raise FileNotFoundError(f"no saved learned agent at {path} (missing {meta_file})")
        meta = validation.read_json_file(meta_file, AGENT_FILE, max_bytes=_MAX_META_BYTES)
        if not isinstance(meta, dict):
            raise AgentFileError(f"{meta_file} must hold a JSON object")
        version = meta.get("format_version")
        if version not in (1, FORMAT_VERSION):
            raise AgentFileError(
                f"{meta_file}: format_version {version!r}; this rds-gym reads 1 and {FORMAT_VERSION}"
            )
        for key in ("env_id", "variant"):
            if not isinstance(meta.get(key), str):
                raise AgentFileError(
                    f"{meta_file} has no {key!r} (a learned agent records what it was trained on)"
                )
        from rds_gym.agents.files import UnsafeAgentError

        registered_env_id(meta["env_id"], f"{meta_file}: its env_id", error=UnsafeAgentError)
        variant = get_variant(meta["variant"])
        config = meta.get("config")
        if config is None and (directory / "config.json").is_file():
            config = validation.read_json_file(directory / "config.json", "agent's config.json")
        if not isinstance(config, dict):
            raise AgentFileError(f"{meta_file}: no config recorded (neither in agent.json nor config.json)")
        plan = variant.plan(config)
        if "spaces" in meta:
            obs_space = box_from_json("spaces.observation", meta["spaces"].get("observation"))
            act_space = box_from_json("spaces.action", meta["spaces"].get("action"))
        else:
            obs_space, act_space = _env_spaces(meta["env_id"], meta.get("env_kwargs") or {})
        model = load_sb3_model(
            directory / MODEL_FILE, variant.algo, obs_space, act_space,
            {**plan.algo_kwargs, **variant.rebuilt_entries(plan)}, trust=trust,
        )  # fmt: skip
        normalizer = None
        if meta.get("normalized"):
            if (directory / NORM_FILE).exists():
                normalizer = ObsNormalization.load(directory / NORM_FILE)
            else:
                normalizer = read_vecnormalize_pickle(directory / LEGACY_NORM_FILE, trust=trust)
            if normalizer.n_obs != int(np.prod(obs_space.shape)):
                raise AgentFileError(
                    f"{directory}: normalisation statistics do not match the model's observations"
                )
        residual: Any = None
        if meta.get("residual") is not None:
            from rds_gym.agents.wrappers import RDSResidualMap, ResidualMap

            cfg = meta["residual"]
            try:
                if isinstance(cfg, dict) and cfg.get("kind") == RDSResidualMap.KIND:
                    residual = RDSResidualMap.load(cfg, directory)  # a DS agent file: no pickle
                else:
                    residual = ResidualMap.from_config(cfg)
            except (KeyError, TypeError, ValueError) as exc:
                raise AgentFileError(f"{meta_file}: malformed residual map: {exc}") from None
        return cls(model, normalizer, meta, residual)

    def __repr__(self) -> str:
        return f"LearnedAgent(variant={self.variant!r}, env={self.env_id}, shape={self.shape!r})"


def _env_spaces(env_id: str, env_kwargs: dict[str, Any]) -> tuple[Any, Any]:
    """The observation and action spaces of a registered environment, from its task spec (no
    simulation; any other id is refused before gymnasium sees it: ids come from files here)."""
    from rds_gym.envs import task_spec

    spec = task_spec(env_id, **env_kwargs)
    return spec.observation_space(), spec.action_space()
