"""One agent loader for the command line, the bench and users: :func:`load_agent`.

``load_agent(x)`` accepts

- a registered method name (``"Linear+RDS"``, see :func:`rds_gym.catalogue.method_names`): a
  :class:`~rds_gym.agents.ds_agent.DSAgent` is fitted on the environment's training demonstrations
  (``env_id`` and, for LasaDraw, ``shape`` are then required; ``method_params`` set the method's
  parameters, e.g. ``{"t_f": 5.0, "c_bar": 2.0}``);
- a saved DS agent, a ``.npz`` file in rds-gym's safe format;
- a project-trained learned agent: its directory (``agent.json`` + ``model.zip`` +
  ``normalization.npz``) or the ``agent.json`` in it;
- an rl-baselines3-zoo run folder (``logs/<algo>/<env>_<n>/``, holding ``<env>.zip`` and the
  ``<env>/`` folder with ``config.yml``, ``args.yml`` and, if normalised, ``vecnormalize.pkl``), or
  a model ``.zip`` inside one (``best_model.zip``, a checkpoint);
- any other ``.zip``: a plain stable-baselines3 archive written by ``model.save`` (PPO, A2C, SAC,
  TD3, TQC), read without unpickling (:mod:`rds_gym.agents.sb3_archive`); ``env_id`` (default
  ``rds_gym/LasaDraw-v0``) and ``shape`` then say the task it was trained on.

Nothing in a loaded file is executed (see :mod:`rds_gym.agents.files`): the zoo's YAML files are read
with a safe loader that knows only the ``OrderedDict`` tag the zoo writes, its ``vecnormalize.pkl``
with the restricted unpickler, the model archive with every serialised entry rebuilt. An archive
holding anything else is refused with :class:`~rds_gym.agents.files.UnsafeAgentError` unless
``trust=True`` (CLI ``--trust``): pass it only for files you trust, since SB3 then unpickles them.

Paths that are not regular files or directories (FIFOs, devices) are refused before they are opened;
``env_id`` / ``shape``, when given, must match what a saved agent was trained on.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import numpy as np
import yaml  # type: ignore[import-untyped]

from rds_gym import limits, validation
from rds_gym.agents.files import AgentFileError
from rds_gym.envs import is_lasa, registered_env_id

__all__ = ["load_agent", "load_zoo_agent", "read_zoo_yaml"]

_MAX_YAML_BYTES = 1024 * 1024


def _method_names() -> tuple[str, ...]:
    from rds_gym.catalogue import method_names

    return tuple(method_names())


def load_agent(
    path_or_name: str | os.PathLike,
    *,
    env_id: str | None = None,
    shape: str | None = None,
    trust: bool = False,
    env: Any = None,
    method_params: dict[str, Any] | None = None,
) -> Any:
    """The agent named or stored at ``path_or_name`` (see the module docstring).

    Parameters
    ----------
    path_or_name : a registered method name, or a path to a saved agent.
    env_id, shape : the task; required to fit a method by name (unless ``env`` is given), checked
        against a saved agent otherwise (``None``: take the agent's own).
    trust : allow executing pickled code from a model archive (only for files you trust).
    env : an environment of the task, or its TaskSpec (:func:`rds_gym.envs.task_spec`; a DS agent then
        acts in that spec).
    method_params : parameters of the method fitted by name.
    """
    if not isinstance(trust, bool):
        raise TypeError(f"trust must be a bool, got {trust!r}")
    if method_params is not None and not isinstance(method_params, dict):
        raise TypeError(f"method_params must be a dict, got {type(method_params).__name__}")
    if env is not None:
        from rds_gym.envs import task_spec

        spec = task_spec(env)
        if env_id is not None and env_id != spec.env_id:
            raise ValueError(f"env_id {env_id!r} is not the given env's {spec.env_id!r}")
        env_id, shape = spec.env_id, spec.shape if shape is None else shape
    if env_id is not None:
        from rds_gym.envs import ENV_IDS

        validation.choice("env_id", env_id, ENV_IDS)
    name = os.fspath(path_or_name) if isinstance(path_or_name, (str, os.PathLike)) else None
    if name is None:
        raise TypeError(f"path_or_name must be a method name or a path, got {path_or_name!r}")
    if name in _method_names():
        return _fit_method(name, env_id, shape, env, method_params or {})
    if method_params:
        raise ValueError("method_params are for fitting a method by name, not for a saved agent")
    path = Path(name)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(
            f"{name!r} is neither a registered method ({', '.join(_method_names())}) nor an existing path"
        ) from None
    if not stat.S_ISDIR(st.st_mode):
        validation.check_regular_file(path, "agent path")  # a FIFO or device is never opened
    if stat.S_ISDIR(st.st_mode):
        agent = _load_directory(path, trust)
    elif path.suffix == ".npz":
        agent = _load_ds_file(path, env)
    elif path.name == "agent.json":
        agent = _load_directory(path.parent, trust)
    elif path.suffix == ".zip" and _zoo_params_dir(path.parent) is not None:
        agent = load_zoo_agent(path.parent, model=path, trust=trust)
    elif path.suffix == ".zip" and path.name == "model.zip" and (path.parent / "agent.json").is_file():
        agent = _load_directory(path.parent, trust)
    elif path.suffix == ".zip":
        from rds_gym.agents.sb3_archive import load_sb3_archive

        agent = load_sb3_archive(path, env_id=env_id, shape=shape, trust=trust)
    else:
        raise AgentFileError(
            f"{path} is not an agent: expected a DS agent .npz, a learned agent's directory (or its "
            "agent.json), an rl-baselines3-zoo run folder, or a stable-baselines3 model .zip"
        )
    if env_id is not None or shape is not None:
        own_spec = getattr(agent, "spec", None)
        own_env, own_shape = (
            (own_spec.env_id, own_spec.shape) if own_spec is not None else (agent.env_id, agent.shape)
        )
        agent.check_compatible(env_id or own_env, shape if shape is not None else own_shape)
    return agent


def _fit_method(name: str, env_id: str | None, shape: str | None, env: Any, params: dict[str, Any]) -> Any:
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.envs import task_spec

    if env is not None:
        return DSAgent.from_spec(task_spec(env), name, **params)
    if env_id is None:
        raise ValueError(f"fitting {name} needs the task: pass env_id (and shape for LasaDraw) or env")
    from rds_gym.agents.training import env_kwargs_for

    kwargs = env_kwargs_for(env_id, shape)
    if is_lasa(env_id) and shape is None:
        raise ValueError(f"fitting {name} on {env_id} needs a shape (one of the LASA shapes)")
    return DSAgent.from_spec(task_spec(env_id, **kwargs), name, **params)


def _load_ds_file(path: Path, env: Any) -> Any:
    from rds_gym import persistence
    from rds_gym.agents.ds_agent import DSAgent

    header = persistence.read_header(path)
    kind = header.get("model", {}).get("type") if isinstance(header.get("model"), dict) else None
    if kind != "DSAgent":
        raise AgentFileError(f"{path} holds a {kind!r} model, not a DS agent (DSAgent.save writes those)")
    return DSAgent.load(path, env=env)


def _load_directory(directory: Path, trust: bool) -> Any:
    from rds_gym.agents.learned import LearnedAgent

    if (directory / "agent.json").exists() or (directory / "agent.json").is_symlink():
        return LearnedAgent.load(directory, trust=trust)
    if _zoo_params_dir(directory) is not None:
        return load_zoo_agent(directory, trust=trust)
    raise AgentFileError(
        f"{directory} holds no agent: neither agent.json (rds-gym train) nor an rl-baselines3-zoo run "
        "(<env>.zip with <env>/config.yml)"
    )


# -- rl-baselines3-zoo run folders ---------------------------------------------------------------------
class _ZooLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` plus the one Python tag rl-baselines3-zoo writes (``OrderedDict``)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    if not isinstance(node, yaml.SequenceNode):
        raise yaml.constructor.ConstructorError(None, None, "OrderedDict needs a sequence", node.start_mark)
    (items,) = loader.construct_sequence(node, deep=True) or [[]]
    out: dict[str, Any] = {}
    for pair in items:
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise yaml.constructor.ConstructorError(
                None, None, "OrderedDict items are pairs", node.start_mark
            )
        out[str(pair[0])] = pair[1]
    return out


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)


def read_zoo_yaml(path: str | os.PathLike) -> Any:
    """A YAML file written by rl-baselines3-zoo (``config.yml``, ``args.yml``), read without executing
    anything (any Python tag other than ``OrderedDict`` is refused)."""
    data = validation.read_regular_file(path, "zoo YAML file", max_bytes=_MAX_YAML_BYTES)
    try:
        return limits.safe_yaml_load(data.decode("utf-8"), _ZooLoader, what=f"zoo YAML file {path}")
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as exc:
        raise AgentFileError(f"{path}: not a YAML file rds-gym can read safely: {exc}") from None
    except validation.ResourceLimitError as exc:
        raise AgentFileError(str(exc)) from None


def _zoo_params_dir(folder: Path) -> Path | None:
    """``folder/<env>/`` holding ``config.yml`` (the zoo's layout), if there is exactly one."""
    if not folder.is_dir():
        return None
    found = [p for p in sorted(folder.iterdir()) if p.is_dir() and (p / "config.yml").is_file()]
    return found[0] if len(found) == 1 else None


def _zoo_env_id(args: dict[str, Any], params_dir: Path) -> str:
    from rds_gym.envs import ENV_IDS

    env = args.get("env")
    if isinstance(env, dict):  # EnvironmentName, dumped as an object
        env = env.get("gym_id")
    if not isinstance(env, str):
        candidates = [e for e in ENV_IDS if e.replace("/", "-").replace(":", "-") == params_dir.name]
        env = candidates[0] if candidates else None
    from rds_gym.agents.files import UnsafeAgentError

    where = f"{params_dir.parent}: a zoo run whose args.yml"
    return registered_env_id(env, where, error=UnsafeAgentError)


def load_zoo_agent(
    folder: str | os.PathLike, model: str | os.PathLike | None = None, trust: bool = False
) -> Any:
    """A :class:`~rds_gym.agents.learned.LearnedAgent` from an rl-baselines3-zoo run folder.

    ``model`` picks the archive (default: the final ``<env>.zip``, else ``best_model.zip``). The
    hyper-parameters come from ``<env>/config.yml``, the env id and ``env_kwargs`` from
    ``<env>/args.yml``, the algorithm from ``args.yml`` (or the folder two levels up, ``logs/<algo>/``).
    """
    from rds_gym.agents.config import ZOO_KEYS, algo_parameters, literal, parse_wrappers, schedule
    from rds_gym.agents.files import UnsafeAgentError, load_sb3_model, read_vecnormalize_pickle
    from rds_gym.agents.learned import LearnedAgent, _env_spaces

    folder = Path(folder)
    params_dir = _zoo_params_dir(folder)
    if params_dir is None:
        raise AgentFileError(f"{folder} is not an rl-baselines3-zoo run folder (no <env>/config.yml)")
    config = read_zoo_yaml(params_dir / "config.yml")
    args = read_zoo_yaml(params_dir / "args.yml") if (params_dir / "args.yml").exists() else {}
    if not isinstance(config, dict) or not isinstance(args, dict):
        raise AgentFileError(f"{params_dir}: config.yml / args.yml must be mappings")
    env_id = _zoo_env_id(args, params_dir)
    try:  # before anything else is read: a wrapper the file names is never imported
        wrappers = parse_wrappers(config.get("env_wrapper"))
    except validation.UnsafeFileError as exc:
        raise UnsafeAgentError(f"{params_dir}/config.yml: {exc}") from None
    algo_name = str(args.get("algo") or folder.parent.name).lower()
    import stable_baselines3

    algos = {n.lower(): getattr(stable_baselines3, n) for n in ("PPO", "A2C", "SAC", "TD3", "DDPG")}
    try:
        import sb3_contrib  # type: ignore[import-not-found]

        algos.update({n.lower(): getattr(sb3_contrib, n) for n in ("TQC", "TRPO", "ARS", "CrossQ")})
    except ImportError:
        pass
    if algo_name not in algos:
        raise AgentFileError(f"{folder}: unknown algorithm {algo_name!r}; known: {sorted(algos)}")
    algo = algos[algo_name]
    env_kwargs = args.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise AgentFileError(f"{params_dir}/args.yml: env_kwargs must be a mapping")
    env_kwargs = {**(config.get("env_kwargs") or {}), **env_kwargs}
    params = set(algo_parameters(algo))
    algo_kwargs: dict[str, Any] = {k: v for k, v in config.items() if k in params}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if isinstance(algo_kwargs.get(key), (str, int, float)):
            algo_kwargs[key] = schedule(key, algo_kwargs[key])
    algo_kwargs["policy_kwargs"] = literal("policy_kwargs", config.get("policy_kwargs") or {}) or {}
    unknown = sorted(set(config) - params - set(ZOO_KEYS))
    if unknown:
        raise AgentFileError(f"{params_dir}/config.yml: keys rds-gym does not know {unknown}")
    if model is None:
        final = folder / f"{params_dir.name}.zip"
        model = final if final.exists() else folder / "best_model.zip"
    obs_space, act_space = _env_spaces(env_id, env_kwargs)
    sb3_model = load_sb3_model(
        model,
        algo,
        obs_space,
        act_space,
        {**algo_kwargs, **_off_policy_entries(algo, config, act_space)},
        trust=trust,
    )
    normalizer = None
    if literal("normalize", config.get("normalize", False)) not in (False, None):
        normalizer = read_vecnormalize_pickle(params_dir / "vecnormalize.pkl", trust=trust)
    from rds_gym.agents.wrappers import RDSResidualAction, ResidualDSAction

    residual = None
    residual_kw = [(cls, kw) for cls, kw in wrappers if cls in (ResidualDSAction, RDSResidualAction)]
    if len(residual_kw) > 1:
        raise AgentFileError(f"{params_dir}/config.yml: more than one residual env_wrapper")
    if residual_kw:
        from rds_gym.envs import make

        # (an RDS residual run's base is fitted again here, on the same demonstrations: a zoo run
        # folder does not hold it)
        cls, kw = residual_kw[0]
        e = cls(make(env_id, **env_kwargs), **kw)
        residual = e.residual
        e.close()
    meta = {
        "env_id": env_id,
        "shape": env_kwargs.get("shape", _default_shape(env_id)),
        "variant": f"zoo-{algo_name}",
        "algo": algo.__name__,
        "seed": int(args.get("seed") or 0) if str(args.get("seed") or "0").lstrip("-").isdigit() else 0,
        "env_kwargs": env_kwargs,
        "source": str(folder),
    }
    agent = LearnedAgent(sb3_model, normalizer, meta, residual)
    if normalizer is not None and normalizer.n_obs != int(np.prod(obs_space.shape)):
        raise AgentFileError(f"{folder}: vecnormalize.pkl does not match the model's observations")
    return agent


def _off_policy_entries(algo: type, config: dict[str, Any], action_space: Any) -> dict[str, Any]:
    """What SB3 pickles for an off-policy model the zoo trained, rebuilt from its ``config.yml``.

    The replay-buffer class (SB3's own when the config names none: ``None`` lets SB3 choose it again,
    as it did when training) and, for SAC / TQC, ``target_entropy``: the config's, else the automatic
    ``-dim(action_space)`` (TQC keeps that as a numpy scalar, which SB3 pickles; a loaded model has no
    env to derive it from again, so it is given as the float).
    ``train_freq`` is rebuilt from the config's own entry, as is the replay buffer of a config that
    names one.
    """
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from rds_gym.agents.config import algo_parameters

    if not issubclass(algo, OffPolicyAlgorithm):
        return {}
    out: dict[str, Any] = {}
    if "replay_buffer_class" not in config:
        out["replay_buffer_class"] = None
    if "target_entropy" in algo_parameters(algo):
        target = config.get("target_entropy", "auto")
        out["target_entropy"] = -float(np.prod(action_space.shape)) if target == "auto" else target
    return out


def _default_shape(env_id: str) -> str | None:
    if not is_lasa(env_id):
        return None
    from rds_gym.envs import task_spec

    return task_spec(env_id).shape
