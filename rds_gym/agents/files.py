"""Saved learned agents: written atomically, read without executing anything.

A project-trained agent is a directory::

    agent.json          what it is: variant, algorithm, env id, shape, env kwargs, spaces, config
    model.zip           stable-baselines3's own archive (``model.save``)
    normalization.npz   observation/return statistics of ``VecNormalize`` in rds-gym's safe format
                        (:mod:`rds_gym.persistence`: npz arrays + checksummed JSON header, no pickle)

**Nothing is executed on load.** SB3's ``model.zip`` stores some entries of its ``data`` member as
base64 cloudpickle (``":serialized:"``): the policy class, the spaces, the schedules, rollout buffers.
SB3's ``PPO.load`` unpickles them unless ``custom_objects`` replaces them. :func:`load_sb3_model`
reads ``data`` as JSON, replaces *every* serialised entry with an object rebuilt from the agent's
config (:data:`REBUILT_ENTRIES`: the policy class from the algorithm, the spaces from ``agent.json``
or the registered environment, the schedules from the config, run-time buffers as empty), and
refuses an archive with any other serialised entry (:class:`UnsafeAgentError`) unless the caller
passes ``trust=True``. The tensors are read by SB3 with ``torch.load(weights_only=True)``. A
``vecnormalize.pkl`` (SB3's and rl-baselines3-zoo's format) is read by a restricted unpickler that
knows only ``VecNormalize``, ``RunningMeanStd``, gymnasium ``Box`` and numpy arrays, builds plain
records instead of those classes and refuses every other global (:func:`read_vecnormalize_pickle`).

**Nothing is lost on save.** :func:`write_files` writes every file of an agent to a temporary file
beside its target, flushes and fsyncs it; only when all are written does it rename them over the old
ones (one ``os.replace`` each), so an error while writing (a full disk) leaves the previous agent
intact and no temporary file behind.

**Loading with plain stable-baselines3** (your own, trusted file)::

    from stable_baselines3 import PPO
    from rds_gym.agents.files import ObsNormalization
    model = PPO.load("run/model.zip", device="cpu")            # SB3 unpickles: trusted files only
    norm = ObsNormalization.load("run/normalization.npz")        # no pickle
    action, _ = model.predict(norm.normalize_obs(obs), deterministic=True)
    # or, as a VecNormalize around your own vector env:  venv = norm.to_vecnormalize(venv)

(a residual-ppo agent's action is then ``ResidualMap.from_config(agent.json["residual"])(obs, action)``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import pickle
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import limits, persistence, validation
from rds_gym.envs import registered_env_id

__all__ = [
    "MAX_ARCHIVE_BYTES",
    "MAX_DATA_BYTES",
    "MAX_POLICY_PARAMETERS",
    "REBUILT_ENTRIES",
    "ObsNormalization",
    "UnsafeAgentError",
    "AgentFileError",
    "box_from_json",
    "box_to_json",
    "check_regular_file",
    "load_sb3_model",
    "read_vecnormalize_pickle",
    "read_sb3_data",
    "serialized_entries",
    "write_files",
]

MAX_ARCHIVE_BYTES = 512 * 1024 * 1024
"""Largest uncompressed size of an SB3 archive, the members of the zip files inside it included
(``policy.pth`` is itself a zip whose tensors may be compressed): a zip bomb is refused first."""

MAX_DATA_BYTES = 16 * 1024 * 1024
"""Largest uncompressed size of an SB3 archive's ``data`` member (JSON; a few kB in practice)."""


class AgentFileError(validation.FileFormatError):
    """A saved agent that cannot be read: malformed files, the wrong kind of file or directory."""


class UnsafeAgentError(AgentFileError, validation.UnsafeFileError):
    """A saved agent that could only be read by executing code from it (pass ``trust=True`` to allow
    pickled entries), or that names what would be imported (an environment id rds-gym does not
    register, a ``module:attr`` string: refused even with ``trust``)."""


# -- regular files only ------------------------------------------------------------------------------
def check_regular_file(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` if it is an existing regular file, never opening it (a FIFO would block):
    :func:`rds_gym.validation.check_regular_file` (``NotRegularFileError`` otherwise)."""
    return validation.check_regular_file(path, what)


# -- writing -----------------------------------------------------------------------------------------
def write_files(
    directory: str | os.PathLike, files: Mapping[str, bytes], remove: tuple[str, ...] = ()
) -> Path:
    """Write ``files`` (name → content) into ``directory`` all or nothing (see the module docstring).

    ``remove`` names files of an older layout that are deleted once the new files are in place.
    Targets that exist but are not regular files are refused before anything is written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for name in files:
        if Path(name).name != name:
            raise ValueError(f"file names must not contain directories, got {name!r}")
        target = directory / name
        validation.check_replaceable(target, "agent file")
    staged: list[tuple[str, Path]] = []
    try:
        for name, data in files.items():
            fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=".tmp")
            staged.append((tmp, directory / name))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    for tmp, target in staged:
        os.replace(tmp, target)
    for name in remove:
        with contextlib.suppress(FileNotFoundError):
            (directory / name).unlink()
    persistence.fsync_dir(directory)
    return directory


# -- observation normalisation in the safe format ---------------------------------------------------
@persistence.register("ObsNormalization")
@dataclass
class ObsNormalization:
    """``VecNormalize``'s statistics: ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``.

    Attributes
    ----------
    obs_mean, obs_var, obs_count : running statistics of the observations.
    ret_mean, ret_var, ret_count : of the discounted returns (reward normalisation).
    clip_obs, clip_reward, epsilon, gamma : ``VecNormalize``'s settings.
    norm_obs, norm_reward : which of the two is normalised.
    """

    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    ret_mean: np.ndarray
    ret_var: np.ndarray
    ret_count: float
    clip_obs: float
    clip_reward: float
    epsilon: float
    gamma: float
    norm_obs: bool
    norm_reward: bool

    def __post_init__(self) -> None:
        self.obs_mean = validation.finite_array("obs_mean", self.obs_mean, ndim=1)
        self.obs_var = validation.finite_array("obs_var", self.obs_var, ndim=1)
        if self.obs_var.shape != self.obs_mean.shape or np.any(self.obs_var < 0):
            raise AgentFileError("obs_var must be non-negative with obs_mean's shape")
        self.ret_mean = validation.finite_array("ret_mean", np.reshape(self.ret_mean, -1))
        self.ret_var = validation.finite_array("ret_var", np.reshape(self.ret_var, -1))
        for name in ("obs_count", "ret_count", "clip_obs", "clip_reward", "epsilon", "gamma"):
            setattr(self, name, validation.real(name, getattr(self, name)))
        if self.epsilon <= 0 or self.clip_obs <= 0:
            raise AgentFileError("epsilon and clip_obs must be positive")
        self.norm_obs, self.norm_reward = bool(self.norm_obs), bool(self.norm_reward)

    @property
    def n_obs(self) -> int:
        return int(self.obs_mean.shape[0])

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """What the policy network sees for ``obs`` (``(n_obs,)`` or ``(N, n_obs)``), as float32."""
        obs = np.asarray(obs, dtype=np.float64)
        if not self.norm_obs:
            return obs.astype(np.float32)
        z = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    @classmethod
    def from_vecnormalize(cls, vn: Any) -> ObsNormalization:
        """The statistics of an SB3 ``VecNormalize`` (or of a record with its attributes)."""
        obs_rms, ret_rms = vn.obs_rms, vn.ret_rms
        return cls(
            np.asarray(obs_rms.mean, dtype=np.float64), np.asarray(obs_rms.var, dtype=np.float64),
            float(obs_rms.count), np.asarray(ret_rms.mean, dtype=np.float64),
            np.asarray(ret_rms.var, dtype=np.float64), float(ret_rms.count), float(vn.clip_obs),
            float(vn.clip_reward), float(vn.epsilon), float(vn.gamma), bool(vn.norm_obs),
            bool(vn.norm_reward),
        )  # fmt: skip

    def to_vecnormalize(self, venv: Any, training: bool = False) -> Any:
        """An SB3 ``VecNormalize`` around ``venv`` carrying these statistics (``training`` off by default)."""
        from stable_baselines3.common.vec_env import VecNormalize

        vn = VecNormalize(
            venv, training=training, norm_obs=self.norm_obs, norm_reward=self.norm_reward,
            clip_obs=self.clip_obs, clip_reward=self.clip_reward, gamma=self.gamma, epsilon=self.epsilon,
        )  # fmt: skip
        rms: Any = vn.obs_rms
        if np.shape(rms.mean) != self.obs_mean.shape:
            raise AgentFileError(
                f"statistics are for {self.n_obs} observations, the env has {np.shape(rms.mean)}"
            )
        rms.mean, rms.var, rms.count = self.obs_mean.copy(), self.obs_var.copy(), self.obs_count
        vn.ret_rms.mean = self.ret_mean.reshape(vn.ret_rms.mean.shape).copy()
        vn.ret_rms.var = self.ret_var.reshape(vn.ret_rms.var.shape).copy()
        vn.ret_rms.count = self.ret_count
        return vn

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        config = {k: getattr(self, k) for k in ("obs_count", "ret_count", "clip_obs", "clip_reward",
                                                 "epsilon", "gamma", "norm_obs", "norm_reward")}  # fmt: skip
        arrays = {k: getattr(self, k) for k in ("obs_mean", "obs_var", "ret_mean", "ret_var")}
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> ObsNormalization:
        try:
            given: dict[str, Any] = {k: arrays[k] for k in ("obs_mean", "obs_var", "ret_mean", "ret_var")}
            return cls(**given, **config)
        except (KeyError, TypeError) as exc:
            raise AgentFileError(f"malformed normalisation statistics: {exc}") from None

    def to_bytes(self) -> bytes:
        """The ``.npz`` file content (rds-gym's safe format)."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "normalization.npz"
            persistence.save(self, path)
            return path.read_bytes()

    @classmethod
    def load(cls, path: str | os.PathLike) -> ObsNormalization:
        """Read statistics written by :meth:`to_bytes` / an agent's ``save``."""
        check_regular_file(path, "normalisation file")
        obj: ObsNormalization = persistence.load(path, cls)
        return obj


# -- a restricted unpickler for vecnormalize.pkl ------------------------------------------------------
class _Record:
    """Stand-in for an allowed class: keeps the pickled state as attributes, runs nothing."""

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict):
            state = {**(state[0] or {}), **state[1]}  # (dict, slots)
        if isinstance(state, dict):
            self.__dict__.update(state)


def _record_factory(*args: Any, **kwargs: Any) -> _Record:
    return _Record()


_NUMPY_ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
}
_RECORD_CLASSES = {
    ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
    ("gymnasium.spaces.box", "Box"),
}
_RECORD_FUNCTIONS = {
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
}


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _NUMPY_ALLOWED:
            import importlib

            return getattr(importlib.import_module(module), name)
        if (module, name) in _RECORD_CLASSES:
            return _Record
        if (module, name) in _RECORD_FUNCTIONS:
            return _record_factory
        if (module, name) == ("collections", "OrderedDict"):
            return dict
        raise UnsafeAgentError(
            f"the pickle refers to {module}.{name}, which loading it would run; only VecNormalize "
            "statistics are read without trust (pass trust=True / --trust for a file you trust)"
        )


def read_vecnormalize_pickle(path: str | os.PathLike, trust: bool = False) -> ObsNormalization:
    """The statistics of SB3's ``vecnormalize.pkl`` (rl-baselines3-zoo writes one beside each model).

    Without ``trust`` only the classes named in the module docstring are known, and none of their
    code runs; any other global raises :class:`UnsafeAgentError`. With ``trust=True`` the file is
    read by ``pickle`` as SB3 does.
    """
    data = validation.read_regular_file(path, "vecnormalize.pkl", max_bytes=64 * 1024 * 1024)
    if trust:
        vn = pickle.loads(data)  # noqa: S301 - the caller vouches for the file
    else:
        try:
            vn = _RestrictedUnpickler(io.BytesIO(data)).load()
        except UnsafeAgentError:
            raise
        except Exception as exc:  # noqa: BLE001 - a malformed pickle, named
            raise AgentFileError(f"{path}: not a VecNormalize pickle ({type(exc).__name__}: {exc})") from None
    for attr in (
        "obs_rms",
        "ret_rms",
        "clip_obs",
        "clip_reward",
        "epsilon",
        "gamma",
        "norm_obs",
        "norm_reward",
    ):
        if not hasattr(vn, attr):
            raise AgentFileError(f"{path}: not a VecNormalize pickle (no {attr!r})")
    try:
        return ObsNormalization.from_vecnormalize(vn)
    except (AttributeError, TypeError, ValueError) as exc:
        raise AgentFileError(f"{path}: malformed VecNormalize statistics: {exc}") from None


# -- SB3 archives without unpickling ------------------------------------------------------------------
def box_to_json(space: Any) -> dict[str, Any]:
    """A ``gymnasium.spaces.Box`` as JSON (low, high, dtype)."""
    return {
        "low": np.asarray(space.low, dtype=float).tolist(),
        "high": np.asarray(space.high, dtype=float).tolist(),
        "dtype": np.dtype(space.dtype).name,
    }


def box_from_json(name: str, value: Any) -> Any:
    """The ``Box`` described by :func:`box_to_json` (``AgentFileError`` if malformed)."""
    from gymnasium import spaces

    try:
        low = np.asarray(value["low"], dtype=np.float64)
        high = np.asarray(value["high"], dtype=np.float64)
        dtype = np.dtype(str(value["dtype"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise AgentFileError(f"{name} must be {{low, high, dtype}}: {exc}") from None
    if low.shape != high.shape or low.ndim != 1 or low.size == 0 or low.size > 10_000 or dtype.kind != "f":
        raise AgentFileError(
            f"{name}: low/high must be equal-length float vectors, got {low.shape}/{high.shape}"
        )
    return spaces.Box(low.astype(dtype), high.astype(dtype), dtype=dtype)  # type: ignore[arg-type]


REBUILT_ENTRIES: tuple[str, ...] = (
    "policy_class",
    "observation_space",
    "action_space",
    "policy_kwargs",
    "lr_schedule",
    "learning_rate",
    "clip_range",
    "clip_range_vf",
    "_last_obs",
    "_last_original_obs",
    "_last_episode_starts",
    "ep_info_buffer",
    "ep_success_buffer",
    "rollout_buffer_class",
    "rollout_buffer_kwargs",
    "_custom_logger",
)
"""The serialised entries of an SB3 on-policy archive that :func:`load_sb3_model` rebuilds."""


def _read_data(path: Path) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(path) as zf:
            try:
                limits.zip_uncompressed_bytes(zf, MAX_ARCHIVE_BYTES, what=str(path))
            except validation.ResourceLimitError as exc:
                raise AgentFileError(str(exc)) from None
            names = zf.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise AgentFileError(f"{path} is not a stable-baselines3 archive (no data / policy.pth)")
            if zf.getinfo("data").file_size > MAX_DATA_BYTES:
                raise AgentFileError(
                    f"{path}: its data member has {zf.getinfo('data').file_size} bytes, above the limit "
                    f"{MAX_DATA_BYTES} (an SB3 model's data is a few kB of JSON)"
                )
            data = json.loads(zf.read("data").decode())
    except zipfile.BadZipFile as exc:
        raise AgentFileError(f"{path} is not a zip archive: {exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AgentFileError(f"{path}: its data member is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise AgentFileError(f"{path}: its data member must be a JSON object")
    return data


def read_sb3_data(path: str | os.PathLike) -> dict[str, Any]:
    """The ``data`` member of an SB3 archive as JSON (nothing unpickled), after the archive's
    uncompressed size, the zips inside it included, is checked against :data:`MAX_ARCHIVE_BYTES`."""
    return _read_data(check_regular_file(path, "model archive"))


def serialized_entries(path: str | os.PathLike) -> list[str]:
    """The entries of an SB3 archive's ``data`` that SB3 would unpickle (``":serialized:"``)."""
    data = _read_data(check_regular_file(path, "model archive"))
    return sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)


def load_sb3_model(
    path: str | os.PathLike,
    algo: Any,
    observation_space: Any,
    action_space: Any,
    algo_kwargs: dict[str, Any],
    trust: bool = False,
) -> Any:
    """``algo.load(path)`` with every serialised entry rebuilt (see the module docstring).

    Parameters
    ----------
    path : the ``model.zip``.
    algo : the SB3 algorithm class (``PPO``, ...).
    observation_space, action_space : the spaces the model was trained on.
    algo_kwargs : the resolved constructor arguments (``policy_kwargs``, ``learning_rate``, ...).
    trust : let SB3 unpickle what is not rebuilt (only for files you trust).
    """
    path = check_regular_file(path, "model archive")
    data = _read_data(path)
    _check_names_nothing_to_import(path, data)
    serialized = {k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v}
    policy_kwargs = dict(algo_kwargs.get("policy_kwargs") or {})
    rebuilt: dict[str, Callable[[], Any]] = {
        "policy_class": lambda: algo.policy_aliases["MlpPolicy"],
        "observation_space": lambda: observation_space,
        "action_space": lambda: action_space,
        "policy_kwargs": lambda: policy_kwargs,
        "lr_schedule": lambda: _constant(algo_kwargs.get("learning_rate", 3e-4)),
        "learning_rate": lambda: algo_kwargs.get("learning_rate", 3e-4),
        "clip_range": lambda: _constant(algo_kwargs.get("clip_range", 0.2)),
        "clip_range_vf": lambda: _maybe_constant(algo_kwargs.get("clip_range_vf")),
        "_last_obs": lambda: None,
        "_last_original_obs": lambda: None,
        "_last_episode_starts": lambda: None,
        "ep_info_buffer": lambda: None,
        "ep_success_buffer": lambda: None,
        "rollout_buffer_class": lambda: None,
        "rollout_buffer_kwargs": lambda: {},
        "_custom_logger": lambda: False,
    }
    # Constructor arguments the caller passes (a variant's rebuilt_entries: off-policy train_freq,
    # replay_buffer_class, target_entropy) are rebuilt from those values too; SB3 re-derives the rest.
    for key, value in algo_kwargs.items():
        if key in serialized and key not in rebuilt:
            rebuilt[key] = _constant_entry(value)
    unknown = sorted(serialized - set(rebuilt))
    if unknown and not trust:
        raise UnsafeAgentError(
            f"{path} holds pickled entries rds-gym cannot rebuild ({', '.join(unknown)}): loading them "
            "would run code from the file. Pass trust=True (CLI: --trust) only for a file you trust."
        )
    custom = {k: rebuilt[k]() for k in serialized if k in rebuilt}
    for key in ("env", "env_id", "env_name", "entry_point"):
        if key in data:  # SB3 never saves them; a string "env" would reach gym.make (which imports)
            custom[key] = None
    _check_policy_size(path, data, policy_kwargs, observation_space, action_space)
    for key in ("policy_class", "observation_space", "action_space"):
        custom.setdefault(key, rebuilt[key]())
    if "policy_kwargs" in data and not isinstance(data["policy_kwargs"], dict):
        custom["policy_kwargs"] = policy_kwargs
    elif "policy_kwargs" not in serialized and isinstance(data.get("policy_kwargs"), dict):
        custom["policy_kwargs"] = {**data["policy_kwargs"], **policy_kwargs}
    try:
        return algo.load(path, device="cpu", custom_objects=custom)
    except (KeyError, RuntimeError, ValueError, TypeError, AttributeError) as exc:
        raise AgentFileError(f"{path}: cannot rebuild the model from its archive: {exc}") from None


def _check_names_nothing_to_import(path: Path, data: dict[str, Any]) -> None:
    """Refuse an archive whose ``data`` names an environment rds-gym does not register.

    SB3's ``load`` passes a string ``data["env"]`` to ``gym.make``, and gymnasium imports the module
    of an id written ``"module:name"``: a file would choose what gets imported. SB3 itself never
    saves ``env``; a registered rds-gym id is tolerated (and never made: :func:`load_sb3_model`
    replaces it by ``None``), anything else is refused here with :class:`UnsafeAgentError`, before
    SB3 or gymnasium sees it, whatever ``trust`` says. So are the other entries an environment could
    be made from (``env_id``, ``env_name``, ``entry_point``).
    """
    for key in ("env", "env_id", "env_name", "entry_point"):
        value = data.get(key)
        if value is None or (isinstance(value, dict) and ":serialized:" in value):
            continue  # absent, or a pickled entry (refused unless trusted, rebuilt otherwise)
        registered_env_id(value, f"{path}: its data entry {key!r}", error=UnsafeAgentError)


MAX_POLICY_PARAMETERS = 20_000_000
"""Largest number of network parameters a loaded model may declare (the project's are < 200 000)."""


def _check_policy_size(
    path: Path, data: dict[str, Any], policy_kwargs: dict[str, Any], observation_space: Any, action_space: Any
) -> None:
    """Refuse a ``net_arch`` whose network would exceed :data:`MAX_POLICY_PARAMETERS` before SB3
    builds it (and rollout / replay buffers above :data:`rds_gym.limits.MAX_BUFFER_ELEMENTS`)."""
    stored = data.get("policy_kwargs")
    net_arch = policy_kwargs.get("net_arch")
    if net_arch is None and isinstance(stored, dict):
        net_arch = stored.get("net_arch")
    n_in = int(np.prod(getattr(observation_space, "shape", ()) or (1,)))
    n_out = int(np.prod(getattr(action_space, "shape", ()) or (1,)))
    try:
        limits.network_parameters("net_arch", net_arch, n_in, n_out, MAX_POLICY_PARAMETERS)
        limits.buffer_elements(
            {k: data.get(k) for k in ("n_steps", "n_envs", "buffer_size", "batch_size")}, n_in, n_out
        )
    except validation.ResourceLimitError as exc:
        raise AgentFileError(f"{path}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise AgentFileError(f"{path}: {exc}") from None


def _constant_entry(value: Any) -> Callable[[], Any]:
    return lambda: value


def _constant(value: Any) -> Callable[[float], float]:
    from stable_baselines3.common.utils import ConstantSchedule  # type: ignore[attr-defined]

    if callable(value):
        return value  # type: ignore[no-any-return]
    return ConstantSchedule(float(value))  # type: ignore[no-any-return]


def _maybe_constant(value: Any) -> Any:
    return None if value is None else _constant(value)
