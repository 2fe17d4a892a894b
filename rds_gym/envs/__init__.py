"""Gymnasium environments on a simulated arm (PyBullet), registered on import.

- ``rds_gym/LasaDraw-v0``: :class:`rds_gym.envs.env.LasaDrawEnv`, draw a LASA shape (700 steps, 17.5 s).
- ``rds_gym/JointReshape-v0``: :class:`rds_gym.envs.env.JointReshapeEnv`, the paper's joint-space
  reshaping on 7 joints (300 steps, 7.5 s).

Registration uses string entry points, so importing this package (and ``rds_gym``) does not import
PyBullet; ``gymnasium.make`` does, when it builds the first environment. Registration is one loop over
:data:`ENV_IDS` (a new task adds one line to its table). The time limit is truncation: each id is
registered with ``max_episode_steps`` = its task's default (``LasaDrawTask.DEFAULT_MAX_STEPS`` = 700,
``JointReshapeTask.DEFAULT_MAX_STEPS`` = 300), and the environment truncates itself at its argument
``max_steps`` (same default), reporting the episode's end in ``info``. Change the limit with
``rds_gym.envs.make(id, max_steps=N)``, which sets both (or ``gymnasium.make(id, max_steps=N,
max_episode_steps=N)``). ``gymnasium.make(id, max_steps=N)`` alone works for ``N`` below the default
(the environment truncates first); above it, gymnasium's ``TimeLimit`` would cut the episode at the
default without the end-of-episode ``info``.

Agents read the task through :func:`task_spec` (a :class:`~rds_gym.envs.spec.TaskSpec`), of an
environment or, without importing PyBullet, of an id and its arguments (``task_spec(id, shape=...)``);
:func:`is_lasa` says whether an id draws LASA shapes; evaluations take each task's perturbation scales
from :func:`perturbations`. :func:`make`
is ``gymnasium.make`` with a clear ``ValueError`` for an id that is not one of :data:`ENV_IDS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
from gymnasium.envs.registration import register, registry

from rds_gym import validation
from rds_gym.envs.spec import TaskSpec

_ENTRY_POINTS: dict[str, tuple[str, int]] = {
    "rds_gym/LasaDraw-v0": ("rds_gym.envs.env:LasaDrawEnv", 700),  # LasaDrawTask.DEFAULT_MAX_STEPS
    "rds_gym/JointReshape-v0": ("rds_gym.envs.env:JointReshapeEnv", 300),  # JointReshapeTask's
}
"""Per id: the entry point and the default time limit (``spec.max_episode_steps``, the task's
``DEFAULT_MAX_STEPS``; a test checks they agree). A new task is one line here."""

ENV_IDS: tuple[str, ...] = tuple(_ENTRY_POINTS)
"""The registered ids."""

_LASA_ENTRY_POINT = "rds_gym.envs.env:LasaDrawEnv"
LASA_ENV_IDS: tuple[str, ...] = tuple(i for i, (ep, _) in _ENTRY_POINTS.items() if ep == _LASA_ENTRY_POINT)
"""The ids whose task draws a LASA shape (their environments take ``shape``)."""

for _env_id in ENV_IDS:
    if _env_id not in registry:
        _entry_point, _limit = _ENTRY_POINTS[_env_id]
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=_limit)


OBSERVATION_KWARGS: tuple[str, ...] = ("reference_offsets", "reference_source", "demos")
"""Environment arguments that change only what an agent observes, never the reward or the metrics of
an episode from a given start: the reference points, where they come from, and ``demos`` (the
demonstrations the guide is chosen among; it also says which ones a reset draws from when none is
named, and every evaluation names one). An agent trained with them acts only in an environment made
with the same values, so every evaluation environment takes them from the agent
(:func:`observation_kwargs`)."""

INFORMATION: tuple[str, ...] = ("state", "goal", "time", "training reference", "scored reference")
"""What an observation can carry (:func:`observed_information`): the arm's own position and velocity,
the goal (fixed per task, so implied by the position), time (the phase), a reference made from the
training demonstrations, and the demonstration the episode is scored against."""


def observation_kwargs(env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The :data:`OBSERVATION_KWARGS` entries of ``env_kwargs`` (``{}`` for ``None``)."""
    return {k: v for k, v in (env_kwargs or {}).items() if k in OBSERVATION_KWARGS}


def observed_information(env_kwargs: dict[str, Any] | None, train_demos: Sequence[int]) -> tuple[str, ...]:
    """What an agent whose environments are made with ``env_kwargs`` observes (:data:`INFORMATION`),
    when ``train_demos`` are the demonstrations it learned from.

    Every observation holds the state, the goal (implied) and the phase; the phase divides time by the
    guide's duration and the reference points follow the guide. The guide is the scored
    demonstration under ``reference_source="scored"``, and may be one when ``demos`` names a
    demonstration outside ``train_demos`` (it is chosen among ``demos``): both count as observing the
    scored reference. Otherwise the reference points (if any) are a training reference.
    """
    kw = observation_kwargs(env_kwargs)
    seen: list[str] = ["state", "goal", "time"]
    demos = kw.get("demos")
    scored = kw.get("reference_source", "training") == "scored" or (
        demos is not None and not set(demos) <= set(train_demos)
    )
    if scored:
        seen.append("scored reference")
    elif kw.get("reference_offsets"):
        seen.append("training reference")
    return tuple(seen)


def agent_observation_kwargs(agent: Any) -> dict[str, Any]:
    """The observation arguments an agent needs its environment made with (``{}`` for agents, such as
    the DS agents, that declare none): the one place evaluations read them from."""
    return dict(getattr(agent, "observation_kwargs", None) or {})


# A name a file must not choose: the environment.
def registered_env_id(value: Any, source: str, error: type[Exception] = validation.UnsafeFileError) -> str:
    """``value`` if it is one of :data:`ENV_IDS`, else ``error`` (default
    :class:`UnsafeFileError`) naming ``source`` (the file it was read from).

    Every environment id read from a file goes through this before ``gymnasium.make`` or
    stable-baselines3 sees it: gymnasium imports the module of an id written ``"module:Name"``
    (and a plugin's module for an id it does not know), so an unchecked id would let the file choose
    what gets imported.
    """
    if isinstance(value, str) and value in ENV_IDS:
        return value
    hint = (
        " (a 'module:...' id would make gymnasium import that module)"
        if isinstance(value, str) and ":" in value
        else ""
    )
    raise error(
        f"{source} names the environment {validation.short_repr(value)}, which is not one of rds-gym's "
        f"registered environments ({', '.join(ENV_IDS)}){hint}; refused, nothing was imported"
    )


def is_lasa(env_id: object) -> bool:
    """Whether ``env_id`` is one of :data:`LASA_ENV_IDS`: its task draws a LASA shape, so an agent for it
    is learned per shape and its episodes have the protocol's seen, held-out and offset starts."""
    return env_id in LASA_ENV_IDS


def registered_id(cls: type) -> str:
    """The id an environment class is registered under (its class name if it is not registered)."""
    entry = f"{cls.__module__}:{cls.__qualname__}"
    return next((env_id for env_id, (ep, _) in _ENTRY_POINTS.items() if ep == entry), cls.__qualname__)


def make(env_id: str, **kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make(env_id, **kwargs)`` for one of :data:`ENV_IDS`.

    ``max_steps=N`` sets the environment's time limit and gymnasium's ``max_episode_steps`` alike.
    An unknown or foreign id raises ``ValueError`` naming the valid ones; bad arguments raise the
    environment's own ``ValueError`` / ``TypeError`` (unknown shape or robot, bad numbers, ...).
    """
    validation.choice("environment id", env_id, ENV_IDS)
    if "max_steps" in kwargs and "max_episode_steps" not in kwargs:
        kwargs["max_episode_steps"] = validation.positive_int("max_steps", kwargs["max_steps"])
    return gymnasium.make(env_id, **kwargs)


def perturbations(env_id: str) -> dict[str, dict[str, Any]]:
    """The evaluation perturbations the task of ``env_id`` declares, in its units: ``gymnasium.make``
    keyword arguments per condition name (``"noise"``, ``"push"``, ``"hold"``), fresh copies.

    Read from the task class (``TASK.PERTURBATIONS`` of the registered environment class), so a new
    task states its own scales; an unknown id raises ``ValueError``, a task that declares none
    ``TypeError``. Imports the environment module (and PyBullet), builds no environment.
    """
    import copy

    from gymnasium.envs.registration import load_env_creator

    validation.choice("environment id", env_id, ENV_IDS)
    cls = load_env_creator(_ENTRY_POINTS[env_id][0])
    table = getattr(getattr(cls, "TASK", None), "PERTURBATIONS", None)
    if table is None:
        raise TypeError(f"the task of {env_id} declares no PERTURBATIONS")
    return {name: copy.deepcopy(dict(kwargs)) for name, kwargs in table.items()}


MAKE_ONLY_KWARGS: tuple[str, ...] = ("max_episode_steps", "disable_env_checker")
"""``gymnasium.make`` keywords that wrap an environment and never reach it (so not its TaskSpec)."""


def task_spec(env: Any, /, **kwargs: Any) -> TaskSpec:
    """The :class:`~rds_gym.envs.spec.TaskSpec` of an rds_gym environment, wrapped or not, or of the
    environment ``gymnasium.make(env, **kwargs)`` would build when ``env`` is an id of :data:`ENV_IDS`.

    From an id nothing is simulated and PyBullet is not even imported (the task is built from the
    data; the arm's joint limits come from its URDF): the spec equals ``env.unwrapped.task_spec`` of the
    made environment, and the arguments are checked as ``gymnasium.make`` checks them (an unknown
    argument raises ``TypeError``, a bad value the environment's own ``ValueError``; the
    :data:`MAKE_ONLY_KWARGS` are accepted and have no effect on the spec). An unknown id raises
    ``ValueError`` naming the valid ones. A TaskSpec is returned as it is; anything else that is not an
    rds_gym environment raises ``ValueError``, and keyword arguments with an environment ``TypeError``.

    >>> task_spec("rds_gym/LasaDraw-v0", shape="Sshape").shape
    'Sshape'
    """
    if isinstance(env, str):
        from gymnasium.envs.registration import load_env_creator

        from rds_gym.envs.core import ArmTaskEnv

        validation.choice("environment id", env, ENV_IDS)
        creator: Any = load_env_creator(_ENTRY_POINTS[env][0])
        assert isinstance(creator, type) and issubclass(creator, ArmTaskEnv), creator  # every id's is one
        env_kwargs = {k: v for k, v in kwargs.items() if k not in MAKE_ONLY_KWARGS}
        return creator.static_task_spec(env, **env_kwargs)
    if kwargs:
        raise TypeError(
            f"task_spec takes keyword arguments only with an environment id, not with {type(env).__name__}"
        )
    if isinstance(env, TaskSpec):
        return env
    spec = getattr(getattr(env, "unwrapped", env), "task_spec", None)
    if not isinstance(spec, TaskSpec):
        raise ValueError(f"task_spec needs an rds_gym environment ({', '.join(ENV_IDS)}), got {env!r}")
    return spec


__all__ = [
    "ENV_IDS",
    "INFORMATION",
    "LASA_ENV_IDS",
    "MAKE_ONLY_KWARGS",
    "OBSERVATION_KWARGS",
    "TaskSpec",
    "agent_observation_kwargs",
    "is_lasa",
    "observed_information",
    "make",
    "observation_kwargs",
    "perturbations",
    "registered_id",
    "registered_env_id",
    "task_spec",
]
