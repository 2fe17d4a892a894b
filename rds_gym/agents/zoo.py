"""rl-baselines3-zoo's ``train``, with the config entry's environment arguments kept.

``python -m rl_zoo3.train --env-kwargs shape:"'Sshape'"`` *replaces* the config entry's ``env_kwargs``
with the command line's: the run then drops ``demos`` and ``reference_offsets`` without a word and
trains a different agent (another observation, all 7 demonstrations) from the one ``rds-gym train``
and the bench train from the same file. ``rds-gym zoo`` takes ``rl_zoo3.train``'s arguments unchanged
and runs it in this process with ``--env-kwargs`` (and ``--eval-env-kwargs``) *merged over* the
entry's ``env_kwargs``, so the command line adds the shape and overrides only what it names::

    rds-gym zoo --algo ppo --env-kwargs shape:"'Sshape'" -n 1000000 --seed 0 -f logs

Defaults that differ from the zoo's: ``--env`` is ``rds_gym/LasaDraw-v0``, ``--conf-file`` the
package's ``<algo>.yml`` (:data:`rds_gym.agents.config.CONFIG_DIR`), ``--gym-packages rds_gym`` is
always passed. ``-n`` is the zoo's ``--n-timesteps`` (default: the entry's ``n_timesteps``, 200 k in
``ppo.yml``; the bench's PPO runs get 1 M, :data:`rds_gym.bench.FULL`'s budgets). The values of
``--env-kwargs`` are Python literals as the zoo reads them (``shape:"'Sshape'"``, ``"demos:[0, 1]"``),
read here without executing anything (:func:`rds_gym.agents.config.literal`). ``--hyperparams
env_kwargs:...`` would replace the whole mapping again and is refused. The run folder
(``logs/<algo>/<env>_<n>``) loads with :func:`rds_gym.agents.loading.load_agent`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rds_gym.agents.config import CONFIG_DIR, literal, load_entry

__all__ = ["DEFAULT_ENV", "main", "merged_env_kwargs", "parse_env_kwargs", "zoo_argv"]

DEFAULT_ENV = "rds_gym/LasaDraw-v0"


def parse_env_kwargs(items: Sequence[str], option: str = "--env-kwargs") -> dict[str, Any]:
    """The zoo's ``key:value ...`` (values are Python literals), read without executing anything."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition(":")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise ValueError(f"{option} takes key:value items, got {item!r}")
        try:
            out[key] = literal(f"{option} {key}", text)
        except ValueError:
            hint = f" (a string is quoted: {key}:\"'{text}'\")" if text.isidentifier() else ""
            raise ValueError(
                f"{option} {item!r}: the value must be a Python literal, as the zoo reads it{hint}"
            ) from None
    return out


def merged_env_kwargs(conf_file: str | Path, env_id: str, given: dict[str, Any]) -> dict[str, Any]:
    """The entry's ``env_kwargs`` in ``conf_file`` (for ``env_id``, else ``default``) with ``given``
    over them: what ``rds-gym train`` and the bench pass to the environment."""
    entry = load_entry(conf_file, env_id)
    base = entry.get("env_kwargs") or {}
    if not isinstance(base, dict):
        raise ValueError(f"{conf_file}: env_kwargs of {env_id!r} must be a mapping")
    return {**base, **given}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rds-gym zoo", add_help=False, allow_abbrev=False)
    p.add_argument("--algo", default="ppo")
    p.add_argument("--env", default=DEFAULT_ENV)
    p.add_argument("-conf", "--conf-file", dest="conf_file")
    p.add_argument("--env-kwargs", dest="env_kwargs", nargs="+")
    p.add_argument("--eval-env-kwargs", dest="eval_env_kwargs", nargs="+")
    p.add_argument("--gym-packages", dest="gym_packages", nargs="+", default=[])
    p.add_argument("-params", "--hyperparams", dest="hyperparams", nargs="+")
    return p


def _kwargs_items(kwargs: dict[str, Any]) -> list[str]:
    return [f"{key}:{value!r}" for key, value in kwargs.items()]


def zoo_argv(argv: Sequence[str]) -> tuple[list[str], dict[str, Any]]:
    """``rl_zoo3.train``'s arguments for ``argv`` (the same arguments), with ``--env-kwargs`` merged
    over the config entry's ``env_kwargs``; and the merged mapping (what the environment is made with)."""
    parser = _parser()
    known, rest = parser.parse_known_args(list(argv))
    handled = [s for action in parser._actions for s in action.option_strings if s.startswith("--")]
    for item in rest:
        name = item.partition("=")[0]
        if name.startswith("--") and name not in handled and any(h.startswith(name) for h in handled):
            raise ValueError(f"write {name} in full (one of {handled}): the zoo would read it past the merge")
    conf = Path(known.conf_file) if known.conf_file else CONFIG_DIR / f"{known.algo}.yml"
    if conf.suffix not in (".yml", ".yaml"):
        raise ValueError(f"--conf-file must be a YAML file (.yml), got {str(conf)!r}")
    if not conf.is_file():
        raise FileNotFoundError(
            f"no config file {conf}"
            + ("" if known.conf_file else f" for --algo {known.algo}: pass --conf-file")
        )
    if any(item.partition(":")[0].strip() == "env_kwargs" for item in known.hyperparams or ()):
        raise ValueError(
            "--hyperparams env_kwargs:... would replace the config's env_kwargs (demos, "
            "reference_offsets, ...); pass --env-kwargs key:value, merged over them"
        )
    env_kwargs = merged_env_kwargs(conf, known.env, parse_env_kwargs(known.env_kwargs or ()))
    out = ["--algo", known.algo, "--env", known.env, "--conf-file", str(conf)]
    out += ["--gym-packages", *dict.fromkeys(["rds_gym", *known.gym_packages])]
    if env_kwargs:
        out += ["--env-kwargs", *_kwargs_items(env_kwargs)]
    if known.eval_env_kwargs:
        given = parse_env_kwargs(known.eval_env_kwargs, "--eval-env-kwargs")
        out += ["--eval-env-kwargs", *_kwargs_items(merged_env_kwargs(conf, known.env, given))]
    if known.hyperparams:
        out += ["--hyperparams", *known.hyperparams]
    return out + rest, env_kwargs


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rl_zoo3.train`` in this process with :func:`zoo_argv`'s arguments; ``-h`` is the zoo's."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        zoo_args = ["--help"]
    else:
        zoo_args, env_kwargs = zoo_argv(argv)
        print(f"rds-gym zoo: env_kwargs {env_kwargs} (the config's, merged with --env-kwargs)")
    try:
        from rl_zoo3.train import train as zoo_train
    except ImportError:
        raise ImportError("rds-gym zoo needs rl-baselines3-zoo: pip install 'rds-gym[zoo]'") from None
    import torch

    threads = torch.get_num_threads()
    old = sys.argv
    sys.argv = ["rl_zoo3.train", *zoo_args]
    try:
        zoo_train()
    except SystemExit as exc:  # argparse's --help and usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        sys.argv = old
        torch.set_num_threads(threads)
    return 0


if __name__ == "__main__":
    sys.exit(main())
