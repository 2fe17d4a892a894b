"""Hyper-parameter files of the learned baselines, in rl-baselines3-zoo's format.

A config file (``rds_gym/agents/configs/<file>.yml``) maps an environment id (or ``default``) to an
entry with the zoo's own keys (``n_envs``, ``n_timesteps``, ``policy``, ``normalize``, ``policy_kwargs``,
``env_kwargs``, ``env_wrapper``, ``vec_env_wrapper``, ``callback``, ``frame_stack``, ``monitor_kwargs``)
plus the algorithm's constructor arguments, with the zoo's semantics:

- ``policy_kwargs`` and ``normalize`` may be Python expressions in strings (``"dict(net_arch=[64, 64])"``);
  they are read here by a small literal evaluator (:func:`literal`) that accepts ``dict(...)`` calls,
  literals and the activation classes ``nn.ReLU``/``nn.Tanh``/... and nothing else, so a config file
  cannot run code (the zoo itself calls ``eval``);
- ``learning_rate`` / ``clip_range`` (and the like) given as ``"lin_<v>"`` decay linearly from ``v`` to 0;
- ``env_wrapper`` is a dotted name, or a list of names / ``{name: kwargs}`` mappings, applied in order;
  only the wrappers in :data:`rds_gym.agents.wrappers.WRAPPERS` are accepted;
- ``normalize: true`` (or ``"dict(norm_obs=..., norm_reward=...)"``) wraps the vector env in SB3's
  ``VecNormalize`` with the algorithm's ``gamma``.

Sections that are not zoo keys belong to a variant and are declared by it (bc-ppo's and bc's ``bc``,
sac-demo's ``demo``). The zoo would pass any key of an entry to the algorithm, so the files keep them
out of the entries: section ``<name>`` lives in the file's top-level table ``rds_gym_<name>``
(:func:`section_table`), keyed by environment id (else ``default``) like the entries, which the zoo
never reads (it reads only the entry of the environment it trains). :func:`load_entry` with
``sections`` puts them back into the entry, where a config override (``config={"bc": {...}}``) also
sets them. For an entry that carries a section itself, :func:`zoo_entry` gives it as the zoo accepts
it and :func:`zoo_config_file` writes such a file.

Command-line overrides follow the zoo's ``--hyperparams key:value`` (:func:`parse_overrides`; values
are YAML scalars or the zoo's string expressions).
"""

from __future__ import annotations

import ast
import copy
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml  # type: ignore[import-untyped]

from rds_gym import limits, validation

__all__ = [
    "CONFIG_DIR",
    "SECTION_TABLE_PREFIX",
    "ZOO_KEYS",
    "LinearSchedule",
    "Plan",
    "apply_wrappers",
    "literal",
    "load_entry",
    "parse_overrides",
    "parse_wrappers",
    "resolve",
    "schedule",
    "section_table",
    "zoo_config_file",
    "zoo_entry",
]

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
"""Where the per-variant YAML files live."""

ZOO_KEYS: tuple[str, ...] = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
    "monitor_kwargs",
)
"""rl-baselines3-zoo's own keys (``ExperimentManager._preprocess_hyperparams``), besides the algorithm's."""

_UNSUPPORTED_ZOO_KEYS = ("frame_stack", "callback", "vec_env_wrapper", "monitor_kwargs")
_IMPORTING_ZOO_KEYS = ("callback", "vec_env_wrapper")
"""Zoo keys whose values are dotted names the zoo imports: refused by name, never imported."""
_SET_BY_TRAIN = ("verbose", "seed", "tensorboard_log", "device", "env", "_init_setup_model")
_SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")


# -- a literal evaluator for the zoo's string expressions --------------------------------------------
def _activations() -> dict[str, Any]:
    import torch

    names = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Identity")
    return {name: getattr(torch.nn, name) for name in names}


def literal(name: str, text: Any) -> Any:
    """The value of a zoo string expression such as ``"dict(log_std_init=-1, net_arch=[64, 64])"``.

    Accepted: numbers, strings, ``True``/``False``/``None``, lists, tuples, ``{...}`` dicts,
    ``dict(key=value, ...)`` calls and ``nn.<Activation>`` / ``th.nn.<Activation>`` names (ReLU, Tanh,
    ELU, LeakyReLU, GELU, SiLU, Sigmoid, Softplus, Identity). Anything else raises ``ValueError``:
    nothing in a config file is executed. A non-string is returned unchanged.
    """
    if not isinstance(text, str):
        return text
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ValueError(
            f"{name} must be a Python literal such as 'dict(...)', got {text!r}: {exc}"
        ) from None
    acts = _activations()

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, (ast.List, ast.Tuple)):
            items = [ev(e) for e in node.elts]
            return items if isinstance(node, ast.List) else tuple(items)
        if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
            return {ev(k): ev(v) for k, v in zip(node.keys, node.values, strict=True)}  # type: ignore[arg-type]
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
            if node.args or any(kw.arg is None for kw in node.keywords):
                raise ValueError(f"{name}: dict(...) takes keyword arguments only, in {text!r}")
            return {kw.arg: ev(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute):
            parts = []
            inner: ast.AST = node
            while isinstance(inner, ast.Attribute):
                parts.append(inner.attr)
                inner = inner.value
            if isinstance(inner, ast.Name):
                parts.append(inner.id)
            dotted = ".".join(reversed(parts))
            for prefix in ("nn.", "th.nn.", "torch.nn."):
                if dotted.startswith(prefix) and dotted[len(prefix) :] in acts:
                    return acts[dotted[len(prefix) :]]
            raise ValueError(f"{name}: {dotted!r} is not an allowed activation ({', '.join(sorted(acts))})")
        raise ValueError(f"{name}: only literals, dict(...) and nn.<Activation> are allowed, got {text!r}")

    return ev(tree.body)


# -- schedules --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearSchedule:
    """The zoo's ``"lin_<v>"``: ``progress_remaining * initial`` (``initial`` at the start, 0 at the end)."""

    initial: float

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def schedule(name: str, value: Any) -> float | Callable[[float], float]:
    """A positive constant, or the zoo's ``"lin_<v>"`` (:class:`LinearSchedule`)."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            v0 = float(value[4:])
        except ValueError:
            raise ValueError(f"{name} must be a number or 'lin_<number>', got {value!r}") from None
        return LinearSchedule(validation.positive(name, v0))
    return validation.positive(name, value)


# -- wrappers ---------------------------------------------------------------------------------------
Wrappers = list[tuple[type[gym.Wrapper], dict[str, Any]]]


def parse_wrappers(spec: Any) -> Wrappers:
    """The zoo's ``env_wrapper``: a dotted name, or a list of names / ``{name: kwargs}`` mappings."""
    from rds_gym.agents.wrappers import WRAPPERS

    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out: Wrappers = []
    for item in items:
        kwargs: dict[str, Any] = {}
        if isinstance(item, str):
            name = item
        elif isinstance(item, dict) and len(item) == 1:
            name, given = next(iter(item.items()))
            if given is not None and not isinstance(given, dict):
                raise ValueError(
                    f"env_wrapper {validation.short_repr(name)}: its arguments must be a mapping, "
                    f"got {validation.short_repr(given)}"
                )
            kwargs = dict(given or {})
        else:
            raise ValueError(
                f"env_wrapper entries must be a name or {{name: kwargs}}, got {validation.short_repr(item)}"
            )
        cls = WRAPPERS.get(name) if isinstance(name, str) else None
        if cls is None:
            raise validation.UnsafeFileError(
                f"unknown env_wrapper {validation.short_repr(name)}; known: {sorted(WRAPPERS)} (rds-gym "
                "imports no class a config names: only these are accepted)"
            )
        out.append((cls, kwargs))
    return out


@dataclass(frozen=True)
class _Apply:
    wrappers: tuple[tuple[type[gym.Wrapper], tuple[tuple[str, Any], ...]], ...]

    def __call__(self, env: gym.Env) -> gym.Env:
        for cls, kwargs in self.wrappers:
            env = cls(env, **dict(kwargs))
        return env


def apply_wrappers(wrappers: Wrappers) -> Callable[[gym.Env], gym.Env]:
    """A picklable ``wrapper_class`` for ``make_vec_env`` applying ``wrappers`` in order."""
    return _Apply(tuple((cls, tuple(kw.items())) for cls, kw in wrappers))


# -- files -----------------------------------------------------------------------------------------
SECTION_TABLE_PREFIX = "rds_gym_"
"""Section ``<name>`` of a variant lives in its config file's top-level table ``rds_gym_<name>``."""


def section_table(section: str) -> str:
    """The top-level table of a config file holding a variant's ``section`` (``"bc"`` → ``"rds_gym_bc"``)."""
    return SECTION_TABLE_PREFIX + section


def load_entry(file: str | Path, env_id: str, sections: Sequence[str] = ()) -> dict[str, Any]:
    """The entry of ``env_id`` (else ``default``) in a zoo-format YAML file, as a fresh dict.

    Each of ``sections`` is filled from the file's top-level table :func:`section_table` (its
    ``env_id`` item, else ``default``); a section the entry carries itself overrides those keys.
    """
    file = Path(file)
    text = validation.read_regular_file(file, "config file", max_bytes=1024 * 1024)
    try:
        table = limits.safe_yaml_load(text.decode("utf-8"), what=f"config file {file}")
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as exc:
        raise validation.FileFormatError(f"config file {file} is not YAML rds-gym can read: {exc}") from None
    if not isinstance(table, dict):
        raise ValueError(f"config file {file} must map environment ids to hyper-parameters")
    entry = table.get(env_id, table.get("default"))
    if entry is None:
        raise ValueError(f"no hyper-parameters for {env_id!r} (nor 'default') in {file}")
    if not isinstance(entry, dict):
        raise ValueError(
            f"{file}: the entry for {env_id!r} must be a mapping, got {validation.short_repr(entry)}"
        )
    entry = copy.deepcopy(dict(entry))
    for section in sections:
        name = section_table(section)
        settings = table.get(name) or {}
        if not isinstance(settings, dict):
            raise ValueError(f"{file}: {name} must map environment ids to {section} settings")
        given = settings.get(env_id, settings.get("default"))
        if given is None:
            continue
        if not isinstance(given, dict):
            raise ValueError(
                f"{file}: {name}[{env_id!r}] must be a mapping, got {validation.short_repr(given)}"
            )
        own = entry.get(section) or {}
        if not isinstance(own, dict):
            raise ValueError(
                f"{file}: the {section} section of {env_id!r} must be a mapping, "
                f"got {validation.short_repr(own)}"
            )
        entry[section] = {**copy.deepcopy(given), **own}
    return entry


def zoo_entry(entry: dict[str, Any], own_sections: Sequence[str] = ("bc",)) -> dict[str, Any]:
    """``entry`` without the variant-specific sections, i.e. as rl-baselines3-zoo accepts it."""
    return {k: copy.deepcopy(v) for k, v in entry.items() if k not in own_sections}


def zoo_config_file(src: str | Path, dst: str | Path, own_sections: Sequence[str] = ("bc",)) -> Path:
    """Write ``src`` with every entry passed through :func:`zoo_entry` to ``dst`` (for ``rl_zoo3.train``)."""
    with open(src) as fh:
        table = yaml.safe_load(fh)
    out = {k: zoo_entry(v, own_sections) for k, v in table.items()}
    Path(dst).write_text(yaml.safe_dump(out, sort_keys=False))
    return Path(dst)


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """The zoo's ``--hyperparams key:value ...``: each value is read as YAML (``0.99``, ``true``,
    ``lin_3e-4``, ``"dict(net_arch=[64])"``, ``[a, b]``)."""
    out: dict[str, Any] = {}
    for item in items:
        if not isinstance(item, str) or ":" not in item:
            raise ValueError(f"hyper-parameter overrides are key:value, got {item!r}")
        key, _, text = item.partition(":")
        key = key.strip()
        if not key.isidentifier():
            raise ValueError(f"hyper-parameter name must be an identifier, got {key!r}")
        try:
            value = limits.safe_yaml_load(text, what=f"the value of {key!r}")
        except (yaml.YAMLError, RecursionError) as exc:
            raise ValueError(
                f"cannot read the value of {key!r} ({validation.short_repr(text)}): {exc}"
            ) from None
        out[key] = limits.yaml_number(value)
    return out


# -- resolution ------------------------------------------------------------------------------------
@dataclass
class Plan:
    """A config resolved into what training needs.

    Attributes
    ----------
    n_envs : parallel training environments.
    n_timesteps : the config's budget (the zoo's; ``train()`` may run another, and records what ran).
    normalize : ``VecNormalize`` keyword arguments, or ``None`` for no normalisation.
    env_kwargs : extra ``gym.make`` arguments of the training environments.
    wrappers : the ``env_wrapper`` classes and their arguments, in order.
    algo_kwargs : the algorithm's constructor arguments (``policy_kwargs`` included).
    sections : the variant's own sections (e.g. ``bc``), defaults filled in.
    vec_env : ``"dummy"`` or ``"subproc"``.
    """

    n_envs: int
    n_timesteps: int | None
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    wrappers: Wrappers
    algo_kwargs: dict[str, Any]
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    vec_env: str = "dummy"

    @property
    def gamma(self) -> float:
        return float(self.algo_kwargs.get("gamma", 0.99))


def algo_parameters(algo: Any) -> tuple[str, ...]:
    """The constructor arguments a config may set for ``algo`` (an SB3 algorithm class)."""
    names = inspect.signature(algo.__init__).parameters
    return tuple(p for p in names if p not in ("self", "env", "policy", "kwargs"))


def resolve(config: dict[str, Any], algo: type, sections: dict[str, dict[str, Any]] | None = None) -> Plan:
    """Check a config entry and turn it into a :class:`Plan` for ``algo``.

    ``sections`` are the variant's own sections with their defaults (``{"bc": {...}}``); any other
    key must be a zoo key or an ``algo`` argument. Raises ``ValueError`` naming the first bad key.
    """
    if not isinstance(config, dict):
        raise TypeError(f"config must be a dict, got {type(config).__name__}")
    sections = sections or {}
    cfg = dict(config)
    vec_env = validation.choice("vec_env", cfg.pop("vec_env", "dummy"), ("dummy", "subproc"))
    params = algo_parameters(algo)
    for key in _SET_BY_TRAIN:
        if key in cfg:
            raise ValueError(f"config key {key!r} is set by train()'s arguments, not the config")
    unknown = sorted(set(cfg) - set(ZOO_KEYS) - set(params) - set(sections))
    if unknown:
        allowed = sorted(set(ZOO_KEYS) | set(params) | set(sections))
        raise ValueError(f"unknown config keys {unknown}; allowed: {allowed}")
    for key in _UNSUPPORTED_ZOO_KEYS:
        if cfg.get(key) not in (None, {}, []):
            if key in _IMPORTING_ZOO_KEYS:
                raise validation.UnsafeFileError(
                    f"config key {key!r} is a zoo key rds-gym does not support: it names "
                    f"{validation.short_repr(cfg[key])}, a class the zoo would import (rds-gym imports "
                    "nothing a config names)"
                )
            raise ValueError(f"config key {key!r} is a zoo key rds-gym does not support")
    if cfg.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"policy must be 'MlpPolicy', got {cfg['policy']!r}")
    n_envs = validation.positive_int("n_envs", cfg.get("n_envs", 1))
    n_timesteps = cfg.get("n_timesteps")
    if n_timesteps is not None:
        n_timesteps = validation.positive_int(
            "n_timesteps", int(validation.positive("n_timesteps", n_timesteps))
        )
    normalize = literal("normalize", cfg.get("normalize", False))
    if isinstance(normalize, bool):
        normalize = {} if normalize else None
    elif not isinstance(normalize, dict):
        raise ValueError(
            f"normalize must be a bool or dict(norm_obs=..., norm_reward=...), got {normalize!r}"
        )
    else:
        bad = sorted(set(normalize) - {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon"})
        if bad:
            raise ValueError(f"unknown normalize keys {bad}")
    policy_kwargs = literal("policy_kwargs", cfg.get("policy_kwargs", {})) or {}
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"policy_kwargs must be a dict, got {policy_kwargs!r}")
    env_kwargs = cfg.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a mapping, got {env_kwargs!r}")
    wrappers = parse_wrappers(cfg.get("env_wrapper"))
    algo_kwargs = {k: v for k, v in cfg.items() if k in params}
    for key in _SCHEDULED:
        if key in algo_kwargs and algo_kwargs[key] is not None:
            algo_kwargs[key] = schedule(key, algo_kwargs[key])
    for key in ("n_steps", "batch_size", "n_epochs"):
        if key in algo_kwargs:
            algo_kwargs[key] = validation.positive_int(key, algo_kwargs[key])
    gamma = validation.in_range("gamma", algo_kwargs.get("gamma", 0.99), 0.0, 1.0)
    algo_kwargs["policy_kwargs"] = policy_kwargs
    own: dict[str, dict[str, Any]] = {}
    for name, defaults in sections.items():
        given = cfg.get(name) or {}
        if not isinstance(given, dict):
            raise ValueError(f"the {name} section must be a mapping, got {given!r}")
        unknown_own = sorted(set(given) - set(defaults))
        if unknown_own:
            raise ValueError(f"unknown {name} keys {unknown_own}; allowed: {sorted(defaults)}")
        own[name] = {**defaults, **given}
    if normalize is not None:
        normalize = {**normalize, "gamma": gamma}
    return Plan(n_envs, n_timesteps, normalize, dict(env_kwargs), wrappers, algo_kwargs, own, vec_env)
