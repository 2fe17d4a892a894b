"""The search spaces of the learned baselines' hyper-parameter searches (:mod:`rds_gym.agents.search`,
whose docstring holds the protocol): rl-baselines3-zoo's ranges as config overrides, each agent's
configured base as a point of its space, and how a trial's overrides complete the base config."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rds_gym import validation
from rds_gym.agents.training import LASA_ENV_ID
from rds_gym.agents.variant import get_variant
from rds_gym.agents.wrappers import WRAPPERS, PotentialShaping

AGENTS: tuple[str, ...] = ("ppo", "sac", "bc")
"""The searched families."""

NET_ARCH = {"tiny": [64], "small": [64, 64], "medium": [256, 256], "big": [400, 300]}
BC_POLICY_KWARGS = "dict(log_std_init=-2.0, net_arch=dict(pi={pi}, vf=[64, 64]))"
"""``configs/bc.yml``'s policy, the actor's layers ``pi`` searched (value net and log std never train)."""


def base_config(agent: str, env_id: str = LASA_ENV_ID) -> dict[str, Any]:
    """``configs/<agent>.yml``'s entry for ``env_id`` (LasaDraw's by default): what a search starts from."""
    return get_variant(agent).load_config(env_id)


# -- search spaces (rl-baselines3-zoo's rl_zoo3/hyperparams_opt.py) --------------------------------
def sample_ppo(trial: Any) -> dict[str, Any]:
    """zoo's ``sample_ppo_params`` ranges as config overrides for ``configs/ppo.yml`` (4 envs).

    Narrowed: ``learning_rate`` to [1e-5, 3e-3] (zoo: up to 1, which diverges at once and would
    waste a 150 k-step trial), ``n_steps`` (per env, 4 envs) to 64..1024 so a rollout is 256..4096
    steps; ``batch_size`` is capped at the rollout size as zoo does.
    """
    n_steps = trial.suggest_categorical("n_steps", [64, 128, 256, 512, 1024])
    batch = trial.suggest_categorical("batch_size", [32, 64, 128, 256, 512])
    gamma = trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999])
    lr = trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True)
    ent = trial.suggest_float("ent_coef", 1e-8, 0.1, log=True)
    clip = trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3, 0.4])
    epochs = trial.suggest_categorical("n_epochs", [1, 5, 10, 20])
    lam = trial.suggest_categorical("gae_lambda", [0.8, 0.9, 0.92, 0.95, 0.98, 0.99, 1.0])
    grad = trial.suggest_categorical("max_grad_norm", [0.3, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 2.0, 5.0])
    vf = trial.suggest_float("vf_coef", 0.0, 1.0)
    arch = trial.suggest_categorical("net_arch", ["tiny", "small", "medium"])
    log_std = trial.suggest_float("log_std_init", -4.0, 1.0)
    sde = trial.suggest_categorical("use_sde", [False, True])
    cfg: dict[str, Any] = {
        "n_envs": 4,
        "n_steps": n_steps,
        "batch_size": min(batch, 4 * n_steps),
        "gamma": gamma,
        "learning_rate": lr,
        "ent_coef": ent,
        "clip_range": clip,
        "n_epochs": epochs,
        "gae_lambda": lam,
        "max_grad_norm": grad,
        "vf_coef": vf,
        "use_sde": sde,
        "policy_kwargs": (
            f"dict(log_std_init={log_std!r}, net_arch=dict(pi={NET_ARCH[arch]}, vf={NET_ARCH[arch]}))"
        ),
    }
    if sde:
        cfg["sde_sample_freq"] = trial.suggest_categorical("sde_sample_freq", [-1, 8, 16, 32, 64])
    return cfg


def sample_sac(trial: Any) -> dict[str, Any]:
    """zoo's ``sample_sac_params`` ranges as overrides for ``configs/sac.yml``, smaller.

    Narrowed for the 50 k-step budget and this machine: ``learning_rate`` [1e-5, 3e-3];
    ``learning_starts`` {0, 1000, 5000} (zoo's 10 k / 20 k are a fifth of the budget);
    ``train_freq`` {1, 4, 8, 16} with ``gradient_steps = train_freq // 2`` (at least 1, the update-to-
    data ratio 0.5 that ``benchmarks/bench_learners.py`` sized); ``buffer_size`` fixed above the budget.
    """
    tf = trial.suggest_categorical("train_freq", [1, 4, 8, 16])
    arch = trial.suggest_categorical("net_arch", ["small", "medium", "big"])
    log_std = trial.suggest_float("log_std_init", -4.0, 1.0)
    sde = trial.suggest_categorical("use_sde", [False, True])
    return {
        "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256, 512]),
        "learning_starts": trial.suggest_categorical("learning_starts", [0, 1000, 5000]),
        "tau": trial.suggest_categorical("tau", [0.001, 0.005, 0.01, 0.02, 0.05, 0.08]),
        "train_freq": tf,
        "gradient_steps": max(1, tf // 2),
        "buffer_size": 100_000,
        "use_sde": sde,
        "policy_kwargs": f"dict(log_std_init={log_std!r}, net_arch={NET_ARCH[arch]})",
    }


def sample_bc(trial: Any) -> dict[str, Any]:
    """BC's own settings (the ``bc`` section, ``configs/bc.yml``'s ``rds_gym_bc`` table) and its actor's size.

    Ranges, each around the base:

    - ``noisy_copies`` {0, 4, 8, 16}: 0 is plain behaviour cloning (no perturbed copies, what DART is
      measured against), 16 twice the base's 8;
    - ``position_noise`` log-uniform [0.25, 4] mm and ``velocity_noise`` [5, 80] mm/s: a factor 4 either
      side of the base's 1 mm and 20 mm/s, the deviation DART's (Laskey et al. 2017) action noise 0.2 causes
      under the teacher's gain and that noise itself (``configs/bc.yml``'s header);
    - ``tracking_gain`` log-uniform [1.25, 20] /s: a factor 4 either side of the base's 5 /s; at 20 /s the
      teacher corrects half its position error per 25 ms control step (gain x dt = 0.5), short of the
      overshoot at 1;
    - ``epochs`` {50, 100, 200, 400}: the base's 200 needs the tanh network (a ReLU one fits in 60), 400
      twice it; ``batch_size`` {128, 256, 512} and ``learning_rate`` log-uniform [1e-4, 3e-3] (Adam around
      the base's 256 / 1e-3; the RL spaces' learning-rate ceiling 3e-3);
    - the actor ``net_arch`` small / medium / big (:data:`NET_ARCH`; the base is medium).

    The largest cost a point can have (16 copies, 400 epochs, the big network) is ~8 times the base's; the
    ranges stop there so that a trial stays minutes. ``tail_s`` is not searched (the time at rest after
    the demonstration's end); :func:`trial_config` keeps the base's.
    """
    arch = trial.suggest_categorical("net_arch", ["small", "medium", "big"])
    return {
        "bc": {
            "noisy_copies": trial.suggest_categorical("noisy_copies", [0, 4, 8, 16]),
            "position_noise": trial.suggest_float("position_noise", 0.25, 4.0, log=True),
            "velocity_noise": trial.suggest_float("velocity_noise", 5.0, 80.0, log=True),
            "tracking_gain": trial.suggest_float("tracking_gain", 1.25, 20.0, log=True),
            "epochs": trial.suggest_categorical("epochs", [50, 100, 200, 400]),
            "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
            "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        },
        "policy_kwargs": BC_POLICY_KWARGS.format(pi=NET_ARCH[arch]),
    }


SAMPLERS: dict[str, Callable[[Any], dict[str, Any]]] = {"ppo": sample_ppo, "sac": sample_sac, "bc": sample_bc}


def base_params(agent: str, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """The agent's configured base (``configs/<agent>.yml``) as a point of its search space.

    The first trial of every study is this point (enqueued by :func:`run`), so the search starts at what
    the agent would run untuned and can only improve on it. Values the space does not hold are mapped
    to the nearest it does: ``ent_coef`` 0 to the range's floor 1e-8; SB3's defaults fill keys the YAML
    leaves out (``max_grad_norm`` 0.5, ``vf_coef`` 0.5, ``use_sde`` False; SAC ``log_std_init`` -3).
    BC's base is its ``bc`` section's searched keys and its actor's size. ``ValueError`` if the base's
    network is not one of :data:`NET_ARCH`, or (BC) its policy differs from :data:`BC_POLICY_KWARGS` in
    more than the actor's layers.
    """
    from rds_gym.agents.config import literal

    validation.choice("agent", agent, AGENTS)
    cfg = base_config(agent) if base is None else base
    kwargs = literal("policy_kwargs", cfg.get("policy_kwargs") or "dict()")
    arch = kwargs.get("net_arch", [64, 64] if agent == "ppo" else [256, 256])
    if isinstance(arch, dict):
        arch = arch.get("pi")
    names = [name for name, layers in NET_ARCH.items() if list(layers) == list(arch)]
    if not names:
        raise ValueError(f"the base network {arch} of {agent} is not in the search space {NET_ARCH}")
    if agent == "bc":
        if literal("policy_kwargs", BC_POLICY_KWARGS.format(pi=list(arch))) != kwargs:
            raise ValueError(
                f"bc's base policy_kwargs {cfg.get('policy_kwargs')!r} differ from the search's "
                f"{BC_POLICY_KWARGS!r} in more than the actor's layers"
            )
        bc = get_variant("bc").plan(cfg).sections["bc"]
        return {
            "noisy_copies": int(bc["noisy_copies"]), "position_noise": float(bc["position_noise"]),
            "velocity_noise": float(bc["velocity_noise"]), "tracking_gain": float(bc["tracking_gain"]),
            "epochs": int(bc["epochs"]), "batch_size": int(bc["batch_size"]),
            "learning_rate": float(bc["learning_rate"]), "net_arch": names[0],
        }  # fmt: skip
    if agent == "ppo":
        return {
            "n_steps": int(cfg["n_steps"]),
            "batch_size": int(cfg["batch_size"]),
            "gamma": float(cfg["gamma"]),
            "learning_rate": float(cfg["learning_rate"]),
            "ent_coef": max(float(cfg.get("ent_coef", 0.0)), 1e-8),
            "clip_range": float(cfg.get("clip_range", 0.2)),
            "n_epochs": int(cfg["n_epochs"]),
            "gae_lambda": float(cfg.get("gae_lambda", 0.95)),
            "max_grad_norm": float(cfg.get("max_grad_norm", 0.5)),
            "vf_coef": float(cfg.get("vf_coef", 0.5)),
            "net_arch": names[0],
            "log_std_init": float(kwargs.get("log_std_init", 0.0)),
            "use_sde": bool(cfg.get("use_sde", False)),
        }
    return {
        "train_freq": int(cfg["train_freq"]), "net_arch": names[0],
        "log_std_init": float(kwargs.get("log_std_init", -3.0)), "use_sde": bool(cfg.get("use_sde", False)),
        "gamma": float(cfg["gamma"]), "learning_rate": float(cfg["learning_rate"]),
        "batch_size": int(cfg["batch_size"]), "learning_starts": int(cfg["learning_starts"]),
        "tau": float(cfg["tau"]),
    }  # fmt: skip


def trial_config(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """What a trial trains with, as top-level overrides of ``base`` (``train(config=...)`` replaces whole
    top-level keys): :func:`with_shaping_gamma`, and each section the overrides set (a mapping, like
    BC's ``bc``) completed by the base's section, so the keys the space leaves out keep the base's values
    (BC's ``tail_s``), not the code's defaults."""
    out = with_shaping_gamma(base, overrides)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            out[key] = {**base[key], **value}
    return out


def with_shaping_gamma(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``overrides`` plus the base's ``env_wrapper``, every PotentialShaping's gamma set to the trial's."""
    gamma = float(overrides.get("gamma", base.get("gamma", 0.99)))
    wrappers = base.get("env_wrapper")
    if wrappers is None:
        return dict(overrides)
    items = wrappers if isinstance(wrappers, list) else [wrappers]
    out = []
    for item in items:
        if isinstance(item, dict) and len(item) == 1:
            name, kw = next(iter(item.items()))
            if WRAPPERS.get(name) is PotentialShaping:
                item = {name: {**(kw or {}), "gamma": gamma}}
        out.append(item)
    return {**overrides, "env_wrapper": out}
