"""A plain stable-baselines3 archive (``model.save("my.zip")``) as an rds-gym agent, nothing unpickled.

``model.save`` writes a zip holding ``data`` (JSON; entries SB3 cannot write as JSON are base64
cloudpickle, marked ``":serialized:"``) and the tensors (``policy.pth``, ...). SB3's ``load``
unpickles the serialised entries; :func:`load_sb3_archive` never does:

* the algorithm is read from the plain-JSON ``__module__`` SB3 writes beside the pickled policy
  class (``stable_baselines3.common.policies`` with PPO's ``clip_range`` → PPO, without → A2C;
  ``stable_baselines3.sac.policies`` → SAC; ``...td3.policies`` → TD3; ``sb3_contrib.tqc.policies`` →
  TQC), matched against a fixed table: the file chooses nothing that gets imported;
* the spaces come from the registered environment (``env_id``, default ``rds_gym/LasaDraw-v0``, with
  ``shape``) and must have the shapes the archive records;
* ``policy_kwargs`` is read from its JSON; a pickled one (a class inside, e.g. ``activation_fn``) is
  rebuilt only when every class it names is one of :data:`ACTIVATIONS` / :data:`OPTIMIZERS` (by the
  plain-text name SB3 writes beside the pickle), and refused otherwise;
* every other serialised entry is rebuilt (:func:`rds_gym.agents.files.load_sb3_model`: schedules as
  constants of the stored learning rate, run-time buffers empty, SB3's default ``train_freq``), and an
  archive with one rds-gym cannot rebuild is refused with
  :class:`~rds_gym.agents.files.UnsafeAgentError` (unless ``trust=True``);
* the tensors are read by SB3 with ``torch.load(weights_only=True)`` after the uncompressed size of the
  archive, the zips inside it included, is checked (:data:`rds_gym.agents.files.MAX_ARCHIVE_BYTES`),
  and the network's size is checked before it is built;
* an ``env`` entry (SB3 never writes one) must be a registered rds-gym id.

The policy acts on the environment's raw observations (a plain archive holds no ``VecNormalize``
statistics). Only what the policy needs to act is restored: training settings stored as pickles (the
clip-range schedule, ``train_freq``) are SB3's defaults in the loaded model.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.agents.files import AgentFileError, UnsafeAgentError
from rds_gym.envs import is_lasa, registered_env_id

__all__ = ["ACTIVATIONS", "OPTIMIZERS", "load_sb3_archive", "sb3_algorithm"]

DEFAULT_ENV_ID = "rds_gym/LasaDraw-v0"

ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish")
"""``torch.nn`` activation classes a pickled ``policy_kwargs["activation_fn"]`` may name."""

OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
"""``torch.optim`` classes a pickled ``policy_kwargs["optimizer_class"]`` may name."""

_POLICY_MODULES = {
    "stable_baselines3.common.policies": ("PPO", "A2C"),
    "stable_baselines3.sac.policies": ("SAC",),
    "stable_baselines3.td3.policies": ("TD3",),
    "sb3_contrib.tqc.policies": ("TQC",),
}


def sb3_algorithm(data: dict[str, Any], source: str) -> type:
    """The SB3 algorithm class of an archive's ``data`` (see the module docstring); an archive of
    another algorithm or policy raises :class:`~rds_gym.agents.files.AgentFileError`."""
    entry = data.get("policy_class")
    module = entry.get("__module__") if isinstance(entry, dict) else None
    if module not in _POLICY_MODULES:
        raise AgentFileError(
            f"{source}: its policy class is from {validation.short_repr(module)}; a plain archive is read "
            f"for the policies of {', '.join(sorted(_POLICY_MODULES))} (PPO, A2C, SAC, TD3, TQC)"
        )
    names = _POLICY_MODULES[module]
    name = names[0] if len(names) == 1 or "clip_range" in data else names[1]
    if name == "TQC":
        try:
            import sb3_contrib  # type: ignore[import-not-found]
        except ImportError:
            raise AgentFileError(f"{source}: a TQC archive needs sb3-contrib installed") from None
        return sb3_contrib.TQC  # type: ignore[no-any-return]
    import stable_baselines3

    return getattr(stable_baselines3, name)  # type: ignore[no-any-return]


def _named_class(text: Any, allowed: tuple[str, ...], base: str) -> Any:
    """The class ``base.<name>`` (``name`` in ``allowed``) whose ``str()`` is ``text``, else ``None``:
    the text only selects among classes rds-gym names itself."""
    import importlib

    module = importlib.import_module(base)
    for name in allowed:
        cls = getattr(module, name, None)
        if cls is not None and text == str(cls):
            return cls
    return None


def _policy_kwargs(data: dict[str, Any], source: str) -> dict[str, Any]:
    """The archive's ``policy_kwargs`` without unpickling (see the module docstring)."""
    given = data.get("policy_kwargs")
    if given is None:
        return {}
    if not isinstance(given, dict):
        raise AgentFileError(f"{source}: policy_kwargs must be a mapping, got {validation.short_repr(given)}")
    if ":serialized:" not in given:
        return dict(given)
    out: dict[str, Any] = {}
    for key, value in given.items():
        if key in (":type:", ":serialized:"):
            continue
        if key == "activation_fn":
            cls = _named_class(value, ACTIVATIONS, "torch.nn")
        elif key == "optimizer_class":
            cls = _named_class(value, OPTIMIZERS, "torch.optim")
        elif isinstance(value, (bool, int, float, list)) or value is None:
            out[key] = value
            continue
        else:
            cls = None
        if cls is None:
            raise UnsafeAgentError(
                f"{source}: policy_kwargs[{key!r}] is pickled ({validation.short_repr(value)}), and rds-gym "
                f"rebuilds only activation_fn in {list(ACTIVATIONS)} and optimizer_class in "
                f"{list(OPTIMIZERS)}; loading it would run code from the file. Pass trust=True (CLI "
                "--trust) only for a file you trust"
            )
        out[key] = cls
    return out


def _off_policy_defaults(algo: type, data: dict[str, Any], action_space: Any) -> dict[str, Any]:
    """The pickled entries of an off-policy archive, rebuilt as SB3's defaults (none of them changes
    what the policy does): the replay-buffer class (SB3 chooses it again), ``train_freq`` (one step),
    ``action_noise`` (none; ``predict`` adds none) and a pickled ``target_entropy`` (``-dim(action)``)."""
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit

    if not issubclass(algo, OffPolicyAlgorithm):
        return {}
    out: dict[str, Any] = {
        "replay_buffer_class": None,
        "train_freq": TrainFreq(1, TrainFrequencyUnit.STEP),
        "action_noise": None,
    }
    target = data.get("target_entropy")
    if isinstance(target, dict):
        out["target_entropy"] = -float(np.prod(action_space.shape))
    return out


def _check_space(source: str, key: str, stored: Any, space: Any, env: str) -> None:
    shape = stored.get("_shape") if isinstance(stored, dict) else None
    if isinstance(shape, list) and tuple(shape) != tuple(space.shape):
        raise AgentFileError(
            f"{source}: its {key} has shape {tuple(shape)}, {env}'s has {tuple(space.shape)} (the model "
            "was trained on another environment or with other observation options)"
        )


def load_sb3_archive(
    path: str | os.PathLike,
    env_id: str | None = None,
    shape: str | None = None,
    trust: bool = False,
) -> Any:
    """The :class:`~rds_gym.agents.learned.LearnedAgent` of a plain SB3 archive (module docstring).

    Parameters
    ----------
    path : the ``.zip`` written by ``model.save``.
    env_id : the registered rds-gym environment it was trained on (default ``rds_gym/LasaDraw-v0``).
    shape : the LASA shape (required for LasaDraw: the archive does not record it).
    trust : let SB3 unpickle the entries rds-gym cannot rebuild (only for a file you trust).
    """
    from rds_gym.agents.files import load_sb3_model, read_sb3_data
    from rds_gym.agents.learned import LearnedAgent, _env_spaces
    from rds_gym.envs import ENV_IDS

    path = validation.check_regular_file(path, "model archive")
    source = str(path)
    data = read_sb3_data(path)
    stored_env = data.get("env")
    if stored_env is not None and not (isinstance(stored_env, dict) and ":serialized:" in stored_env):
        stored_env = registered_env_id(stored_env, f"{source}: its data entry 'env'", UnsafeAgentError)
        if env_id is not None and env_id != stored_env:
            raise AgentFileError(f"{source} names the environment {stored_env}, not {env_id}")
        env_id = stored_env
    env_id = validation.choice("env_id", env_id or DEFAULT_ENV_ID, ENV_IDS)
    if is_lasa(env_id) and shape is None:
        raise AgentFileError(
            f"{source} is a plain stable-baselines3 archive, which does not record the LASA shape it was "
            "trained on: pass shape= (CLI --shape)"
        )
    env_kwargs: dict[str, Any] = {} if shape is None else {"shape": shape}
    algo = sb3_algorithm(data, source)
    obs_space, act_space = _env_spaces(env_id, env_kwargs)
    where = f"{env_id}" + (f" shape={shape}" if shape else "")
    _check_space(source, "observation_space", data.get("observation_space"), obs_space, where)
    _check_space(source, "action_space", data.get("action_space"), act_space, where)
    algo_kwargs: dict[str, Any] = {"policy_kwargs": _policy_kwargs(data, source)}
    lr = data.get("learning_rate")
    if isinstance(lr, (int, float)) and not isinstance(lr, bool) and np.isfinite(lr):
        algo_kwargs["learning_rate"] = float(lr)
    algo_kwargs.update(_off_policy_defaults(algo, data, act_space))
    model = load_sb3_model(path, algo, obs_space, act_space, algo_kwargs, trust=trust)
    seed = data.get("seed")
    meta = {
        "env_id": env_id,
        "shape": shape,
        "variant": f"sb3-{algo.__name__.lower()}",
        "algo": algo.__name__,
        "seed": seed if isinstance(seed, int) and not isinstance(seed, bool) else 0,
        "env_kwargs": env_kwargs,
        "source": str(Path(path)),
    }
    return LearnedAgent(model, None, meta)
