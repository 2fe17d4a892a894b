"""Command line of rds-gym.

- ``rds-gym bench [--quick]``: DS agents against learned baselines → ``results/bench/`` (the main job);
- ``rds-gym train VARIANT`` (``ppo``, ``bc-ppo``, ``sac``, ...): train one learned baseline
  (``--hyperparams k:v``, ``--eval-freq``, ``--save-freq``, ``--resume DIR``, ``--tensorboard``);
- ``rds-gym evaluate --agent NAME|PATH``: evaluate an agent with the bench's protocol (a method by
  name with ``--params t_f:5``, a saved agent, a zoo run folder; ``--trust`` for pickled archives);
- ``rds-gym record --agent NAME|PATH --out run.gif``: record one episode of an agent;
- ``rds-gym reward-probes``: the reward against scripted degenerate policies on every shape →
  ``results/reward/``;
- ``rds-gym reproduce EXPERIMENT``: the paper's experiments → ``results/paper/``;
- ``rds-gym zoo ARGS``: rl-baselines3-zoo's ``train`` with its own arguments, ``--env-kwargs`` merged
  over the config's ``env_kwargs`` (:mod:`rds_gym.agents.zoo`);
- ``rds-gym replay [ENV]``: replay an environment's reference open loop (smoke test, picture).

Errors in what a user passed (unknown names, bad values, unwritable paths, unreachable clusters) are
printed as one line, ``rds-gym: error: ...``, with exit status 2 (set ``RDS_GYM_TRACEBACK=1`` for the
traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rds_gym.validation import UsageError

EXPERIMENTS = (
    "accuracy",
    "equilibria",
    "sensitivity",
    "tf-sweep",
    "sparsity",
    "highdim",
    "spurious",
    "stall",
    "multimodel",
    "multimodel-rules",
    "gp-readings",
    "sea-scale",
    "retrain",
)
# retrain: once per BLAS kernel, by hand (rds_gym.experiments.retrain); gp-readings and sea-scale,
# diagnostics of the paper's GP setting and SEA scale, take about an hour each.
NOT_IN_ALL = ("retrain", "gp-readings", "sea-scale")
FULL_RESULTS = Path("results/paper")
PARTIAL_RESULTS = Path("results/partial")


def _writable_file(path: str) -> Path:
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"cannot write {out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise UsageError(f"cannot write {out}: permission denied")
    if out.is_symlink():
        raise UsageError(
            f"cannot write {out}: it is a symbolic link, and writing it would replace the link's target"
        )
    if out.exists() and not out.is_file():
        raise UsageError(f"cannot write {out}: it is not a regular file")
    return out


def _out_dir(path: str | None, files: tuple[str, ...]) -> Path | None:
    """``--out`` of a command that writes ``files`` into a directory, checked before any work runs:
    an existing non-directory (``/etc/passwd``, a FIFO), a directory not writable, or a file to
    replace that is a symlink or not a regular file is a :class:`UsageError`."""
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a directory; nothing was run")
    if out.is_dir() and not os.access(out, os.W_OK):
        raise UsageError(f"--out {out}: permission denied; nothing was run")
    for name in files:
        if (out / name).is_symlink():
            raise UsageError(
                f"--out {out}: {name} is a symbolic link, and writing it would replace the link's target; "
                "nothing was run"
            )
        if (out / name).exists() and not (out / name).is_file():
            raise UsageError(f"--out {out}: {name} exists and is not a regular file; nothing was run")
    return out


# -- reproduce --------------------------------------------------------------------------------------
def _reproduce(args: argparse.Namespace) -> int:
    from threadpoolctl import threadpool_limits

    # GP matrices here are small (a few hundred points): BLAS threads only add contention.
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_experiments(args)


def _experiment_module(name: str):  # noqa: ANN202 - a module
    import importlib

    return importlib.import_module(f"rds_gym.experiments.{name.replace('-', '_')}")


def _run_experiments(args: argparse.Namespace) -> int:
    partial = bool(args.shapes)
    if args.out is not None:
        out = Path(args.out)
    else:
        # A run on some shapes must never overwrite the committed full results.
        out = PARTIAL_RESULTS if partial else FULL_RESULTS
    every = tuple(n for n in EXPERIMENTS if n not in NOT_IN_ALL)
    names = every if args.experiment == "all" else (args.experiment,)
    figures = not args.no_figures
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        module = _experiment_module(name)
        kwargs: dict[str, Any] = {"figures": figures}
        if partial and "shapes" in module.run.__code__.co_varnames:
            kwargs["shapes"] = tuple(args.shapes)
        elif partial:
            print(f"[{name}] takes no shapes; running it whole", file=sys.stderr)
        if getattr(args, "models", None):
            if "models" not in module.run.__code__.co_varnames:
                raise UsageError(f"--models is for experiments that re-score committed models, not {name}")
            kwargs["models"] = Path(args.models)
        if getattr(args, "summary_only", False):
            if "summary_only" not in module.run.__code__.co_varnames:
                raise UsageError(f"--summary-only is for `reproduce retrain`, not {name}")
            kwargs["summary_only"] = True
        if getattr(args, "tables", None):
            if "tables" not in module.run.__code__.co_varnames:
                raise UsageError(f"--tables is for `reproduce retrain`, not {name}")
            kwargs["tables"] = tuple(args.tables)
        module.run(out, **kwargs)
        md = out / f"{name.replace('-', '_')}.md"
        if md.exists():
            print(md.read_text())
        print(f"[{name}] written to {out}/", flush=True)
    return 0


# -- replay ------------------------------------------------------------------------------------------
def _env_kwargs(env_id: str, shape: str | None, **kwargs: Any) -> dict[str, Any]:
    """``kwargs`` with ``--shape``; ``UsageError`` for an unknown id or a shape where there are none."""
    from rds_gym.envs import ENV_IDS, is_lasa

    if env_id not in ENV_IDS:
        raise UsageError(f"unknown environment {env_id!r}; rds-gym provides {', '.join(ENV_IDS)}")
    if shape is not None:
        if not is_lasa(env_id):
            raise UsageError(f"{env_id} has no shapes; --shape is for rds_gym/LasaDraw-v0")
        kwargs["shape"] = shape
    return kwargs


def _make_env(env_id: str, shape: str | None, **kwargs):  # noqa: ANN202 - a gymnasium.Env
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)

    return gym.make(env_id, **_env_kwargs(env_id, shape, **kwargs))


def _task_spec(env_id: str, shape: str | None) -> Any:
    """The TaskSpec of ``--env`` / ``--shape`` (no simulation is started)."""
    from rds_gym.envs import task_spec

    return task_spec(env_id, **_env_kwargs(env_id, shape))


def _replay(args: argparse.Namespace) -> int:
    from rds_gym.envs.replay import check_frame_path, replay_reference, save_frame

    if args.out and args.render != "rgb_array":
        raise UsageError("--out saves an rgb_array frame; it cannot be combined with --render human")
    out = check_frame_path(_writable_file(args.out)) if args.out else None
    env = _make_env(args.env, args.shape, render_mode=args.render)
    try:
        res = replay_reference(env, seed=args.seed)
    finally:
        env.close()
    print(
        f"{args.env} {args.shape or ''}: {res.steps} steps, return {res.episode_return:.2f}, "
        f"success {res.is_success}, SEA {res.sea:.4g}, final distance {res.distance_to_goal:.3g}"
    )
    if out is not None and res.frame is not None:
        print(f"frame written to {save_frame(out, res.frame)}")
    return 0


# -- train / evaluate / record ---------------------------------------------------------------------
def _key_values(items: Sequence[str] | None, what: str) -> dict[str, Any]:
    from rds_gym.agents.config import parse_overrides

    try:
        return parse_overrides(list(items or []))
    except ValueError as exc:
        raise UsageError(f"{what}: {exc}") from None


def _train(args: argparse.Namespace) -> int:
    from rds_gym.agents.training import train

    if args.resume is None and args.out is None:
        raise UsageError("--out is required (or --resume DIR to continue a run in place)")
    out = Path(args.out) if args.out else Path(args.resume)
    if args.resume is None:
        _make_env(args.env, args.shape).close()  # validates the env id and shape before a long run
    overrides = _key_values(args.hyperparams, "--hyperparams")
    res = train(
        args.variant, args.env, args.shape, args.timesteps, args.seed, out, config=overrides or None,
        progress_bar=not args.no_progress, tensorboard=args.tensorboard, eval_freq=args.eval_freq,
        eval_starts=args.eval_starts, save_freq=args.save_freq,
        resume_from=None if args.resume is None else Path(args.resume), verbose=0 if args.quiet else 1,
    )  # fmt: skip
    print(
        f"{args.variant} trained for {res.env_steps} env steps in {res.wall_clock_s:.1f} s "
        f"(evaluation {res.eval_seconds:.1f} s) → {res.path}"
    )
    return 0


def _score(args: argparse.Namespace) -> int:
    """``rds-gym score``: the agent's row on the skill track's normalised scale."""
    from rds_gym.bench.score import score_agent

    out = _out_dir(args.out, ("episodes.csv", "score.md"))
    agent, env_id, shape = _load_cli_agent(args)
    name = args.name or Path(args.agent).name
    report = score_agent(agent, shape, env_id, name=name, quick=args.quick)
    text = (
        f"{name} on {env_id} {shape or ''}: normalised SEA score (0 = the unreshaped base system, "
        f"1 = the scripted tracker; higher is better), 95 % intervals\n\n{report.markdown()}\n"
    )
    if out is not None:
        import csv
        import io

        from rds_gym.persistence import atomic_write_bytes

        out.mkdir(parents=True, exist_ok=True)
        buf = io.StringIO()
        fields = sorted({k for e in report.episodes for k in e})
        writer = csv.DictWriter(buf, fieldnames=fields)
        writer.writeheader()
        writer.writerows(report.episodes)
        atomic_write_bytes(out / "episodes.csv", buf.getvalue().encode())
        atomic_write_bytes(out / "score.md", text.encode())
    print(text, end="")
    return 0


def _load_cli_agent(args: argparse.Namespace) -> tuple[Any, str, str | None]:
    """The agent of ``--agent`` and the task it acts in: a saved agent's own, or ``--env`` / ``--shape``."""
    from rds_gym.agents.loading import load_agent
    from rds_gym.catalogue import method_names
    from rds_gym.envs import is_lasa

    params = _key_values(getattr(args, "params", None), "--params")
    if args.agent in method_names():
        env_id = args.env or "rds_gym/LasaDraw-v0"
        if is_lasa(env_id) and args.shape is None:
            raise UsageError(f"--agent {args.agent} on {env_id} needs --shape (the shape to learn and draw)")
        agent = load_agent(args.agent, env=_task_spec(env_id, args.shape), method_params=params)
        return agent, env_id, args.shape
    if params:
        raise UsageError("--params sets a method's parameters; a saved agent has its own")
    path = Path(args.agent)
    if not path.exists() and not path.is_symlink():
        raise UsageError(
            f"--agent {args.agent!r} is neither a registered method ({', '.join(method_names())}) "
            "nor an existing model file"
        )
    agent = load_agent(path, env_id=args.env, shape=args.shape, trust=args.trust)
    spec = getattr(agent, "spec", None)
    env_id = args.env or (spec.env_id if spec is not None else agent.env_id)
    shape = args.shape or (spec.shape if spec is not None else agent.shape)
    return agent, env_id, shape


def _evaluate(args: argparse.Namespace) -> int:
    from rds_gym.bench.evaluate import CONDITIONS, evaluate_agent
    from rds_gym.bench.tables import agent_table

    conditions = tuple(c for c in CONDITIONS if c.name in args.conditions)
    out = _out_dir(args.out, ("episodes.csv", "summary.md"))  # before anything runs
    agent, env_id, shape = _load_cli_agent(args)
    n = len(_task_spec(env_id, shape).references)
    demos = tuple(i % n for i in range(args.episodes))
    t0 = time.perf_counter()
    episodes = evaluate_agent(agent, env_id, shape, conditions=conditions, demos=demos, seed=args.seed)
    name = args.agent if not Path(args.agent).exists() else Path(args.agent).stem
    rows = [
        {**ep, "agent": name, "kind": "eval", "env_id": env_id, "shape": shape, "seed": args.seed,
         "env_samples": 0, "train_seconds": 0.0}
        for ep in episodes
    ]  # fmt: skip
    from rds_gym.bench.summary import _md_table, columns

    lines = [
        f"# {name} on {env_id} {shape or ''} ({len(episodes)} episodes, {time.perf_counter() - t0:.1f} s)"
    ]
    for cond in conditions:
        lines += ["", f"## {cond.name}", "", _md_table(agent_table(rows, env_id, cond.name), columns()[:10])]
    text = "\n".join(lines) + "\n"
    print(text)
    if out is not None:
        import csv
        import io

        from rds_gym.persistence import atomic_write_bytes

        out.mkdir(parents=True, exist_ok=True)
        fields = [k for k in rows[0] if k != "path"]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        atomic_write_bytes(out / "episodes.csv", buf.getvalue().encode())
        atomic_write_bytes(out / "summary.md", text.encode())
        print(f"written to {out}/")
    return 0


def _record(args: argparse.Namespace) -> int:
    """Run a trained agent from one start with rendering; write the frames as a GIF (or the last as PNG)."""

    from rds_gym.agents.episodes import run_episode

    out = _writable_file(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".png"):
        raise UsageError(f"--out must end in .gif (the episode) or .png (its last frame), got {out.name!r}")
    from rds_gym.envs import agent_observation_kwargs

    agent, env_id, shape = _load_cli_agent(args)
    env = _make_env(
        env_id, shape, render_mode="rgb_array", render_size=(args.size, args.size),
        **agent_observation_kwargs(agent),
    )  # fmt: skip
    frames: list[Any] = []

    class _Filming:
        """Passes actions through and renders every ``--every``-th step."""

        def __init__(self) -> None:
            self.k = 0

        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):  # noqa: ANN202
            if suffix == ".gif" and self.k % args.every == 0:
                frames.append(env.render())
            self.k += 1
            return agent.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)

    try:
        rec = run_episode(env, _Filming(), args.demo, args.seed, keep_path=False)
        frames.append(env.render())
    finally:
        env.close()
    from PIL import Image

    from rds_gym.envs.render import draw_colour_key

    # every frame carries its colour key (what the reference, the path and the goal are) and the agent
    title = f"{Path(str(args.agent)).name} on {shape or env_id.split('/')[-1]}"
    images = [Image.fromarray(draw_colour_key(f, title=title)) for f in frames if f is not None]
    if not images:
        raise UsageError(f"{env_id} rendered no frames")
    import io

    from rds_gym.persistence import atomic_write_bytes

    buf = io.BytesIO()
    if suffix == ".png":
        images[-1].save(buf, format="PNG")
    else:
        ms = int(round(1000 * args.every * _control_dt(env_id, shape)))
        images[0].save(
            buf, format="GIF", save_all=True, append_images=images[1:], duration=max(ms, 20), loop=0
        )
    atomic_write_bytes(out, buf.getvalue())  # never through a symlink, never half-written
    print(
        f"{args.agent} on {env_id} {shape or ''} from start {args.demo}: {rec['steps']} steps, "
        f"success {rec['success']}, SEA {rec['sea']:.4g}, final distance {rec['final_distance']:.3g}; "
        f"{len(images)} frame(s) → {out}"
    )
    return 0


def _control_dt(env_id: str, shape: str | None) -> float:
    return float(_task_spec(env_id, shape).control_dt)


# -- parser ------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rds-gym", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    from rds_gym.bench import command as bench_command
    from rds_gym.teach import command as teach_command

    teach_track = bench_command.OtherTrack(
        teach_command.bench_track,
        teach_command.bench_selection,
        teach_command.TEACH_OUT,
        teach_command.QUICK_OUT,
    )
    bench_command.add_parser(sub, partial_root=PARTIAL_RESULTS, other_tracks={"teach": teach_track})

    from rds_gym.bench import reward_report

    reward_report.add_parser(sub)

    teach_command.add_parser(sub)

    from rds_gym.agents.variant import REGISTRY

    t = sub.add_parser("train", help="train a learned baseline (PPO, BC-PPO, residual PPO, ...)")
    t.add_argument("variant", choices=tuple(REGISTRY))
    t.add_argument("--env", default="rds_gym/LasaDraw-v0")
    t.add_argument("--shape", help="LASA shape (LasaDraw only; default the env's, GShape, recorded)")
    t.add_argument("--timesteps", type=int, default=200_000, help="env steps (with --resume: steps to add)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", help="directory for the agent (model, normalisation statistics, curve)")
    t.add_argument(
        "--hyperparams", nargs="+", metavar="KEY:VALUE",
        help="override config entries as the zoo does, e.g. gamma:0.99 learning_rate:lin_3e-4 n_envs:2",
    )  # fmt: skip
    t.add_argument(
        "--eval-freq", type=int, help="evaluate every N env steps (default: 5 evaluations per run)"
    )
    t.add_argument(
        "--eval-starts", choices=("seen", "all", "none"), default="seen",
        help="starts evaluated during training: the training ones (default), all (held-out too), none",
    )  # fmt: skip
    t.add_argument("--save-freq", type=int, help="save a checkpoint every N env steps into OUT/checkpoints/")
    t.add_argument("--resume", metavar="DIR", help="continue training the agent saved in DIR (its config)")
    t.add_argument("--tensorboard", action="store_true", help="also write tensorboard logs into OUT/tb")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--quiet", action="store_true", help="do not print the evaluations")
    t.set_defaults(func=_train)

    agent_help = (
        "a registered method (e.g. Linear+RDS, fitted here), a saved DS agent (.npz), a trained agent's "
        "directory (rds-gym train), or an rl-baselines3-zoo run folder / model .zip"
    )
    trust_help = "allow loading pickled code from a model archive (only for files you trust)"
    e = sub.add_parser(
        "evaluate", help="evaluate an agent (registry name or saved model) with the bench protocol"
    )
    e.add_argument("--agent", required=True, help=agent_help)
    e.add_argument("--env", help="environment id (default: a saved agent's; else rds_gym/LasaDraw-v0)")
    e.add_argument("--shape", help="LASA shape (required to fit a method; a saved agent's own otherwise)")
    e.add_argument("--params", nargs="+", metavar="KEY:VALUE", help="method parameters, e.g. t_f:5 c_bar:2")
    e.add_argument("--trust", action="store_true", help=trust_help)
    e.add_argument("--episodes", type=int, default=7, help="episodes per condition, cycling over the starts")
    e.add_argument("--conditions", nargs="+", default=["clean"], choices=("clean", "noise", "push", "hold"))
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--out", help="directory for episodes.csv and summary.md")
    e.set_defaults(func=_evaluate)

    sc = sub.add_parser(
        "score",
        help="score your own agent under the skill track's protocol, between the reference agents",
    )
    sc.add_argument("--agent", required=True, help=agent_help)
    sc.add_argument("--env", help="environment id (default: a saved agent's; else rds_gym/LasaDraw-v0)")
    sc.add_argument("--shape", help="LASA shape (required to fit a method; a saved agent's own otherwise)")
    sc.add_argument("--params", nargs="+", metavar="KEY:VALUE", help="method parameters, e.g. t_f:5 c_bar:2")
    sc.add_argument("--trust", action="store_true", help=trust_help)
    sc.add_argument("--name", help="the agent's name in the report (default: --agent)")
    sc.add_argument("--quick", action="store_true", help="2 offset draws instead of 20 (a smoke test)")
    sc.add_argument("--out", help="directory for episodes.csv and score.md")
    sc.set_defaults(func=_score)

    rc = sub.add_parser("record", help="record one episode of an agent as a GIF (or its last frame as PNG)")
    rc.add_argument("--agent", required=True, help=agent_help)
    rc.add_argument("--env", help="environment id (default: a saved agent's; else rds_gym/LasaDraw-v0)")
    rc.add_argument("--shape", help="LASA shape (required to fit a method; a saved agent's own otherwise)")
    rc.add_argument("--params", nargs="+", metavar="KEY:VALUE", help="method parameters, e.g. t_f:5")
    rc.add_argument("--trust", action="store_true", help=trust_help)
    rc.add_argument("--demo", type=int, default=0, help="start of this demonstration (default 0)")
    rc.add_argument("--seed", type=int, default=0)
    rc.add_argument("--every", type=int, default=4, help="render every N-th step (default 4)")
    rc.add_argument("--size", type=int, default=320, help="frame width and height in pixels (default 320)")
    rc.add_argument("--out", required=True, help="a .gif (the episode) or .png (its last frame)")
    rc.set_defaults(func=_record)

    rep = sub.add_parser("reproduce", help="reproduce an experiment of the paper into results/paper/")
    rep.add_argument("experiment", choices=(*EXPERIMENTS, "all"))
    rep.add_argument(
        "--out",
        help="output directory (default results/paper; with --shapes results/partial, never the full one)",
    )
    rep.add_argument(
        "--shapes", nargs="+", metavar="SHAPE", help="LASA shapes (default: the 26 single shapes)"
    )
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.add_argument(
        "--models",
        metavar="DIR",
        help="re-score with the fitted models a run committed (e.g. results/paper/models), no re-training",
    )
    rep.add_argument(
        "--tables",
        nargs="+",
        choices=("I", "III", "readings"),
        help="retrain: only these tables' rows (default all: I, III and gp-readings' rows; the others' runs "
        "are kept as they are)",
    )
    rep.add_argument(
        "--summary-only",
        action="store_true",
        help="retrain: no run, only retrain.md re-rendered from the runs' files found",
    )
    rep.set_defaults(func=_reproduce)

    sub.add_parser(
        "zoo",
        add_help=False,
        help="rl-baselines3-zoo's train with its arguments, --env-kwargs merged over the config's "
        "env_kwargs (rds_gym.agents.zoo; pip install 'rds-gym[zoo]')",
    )

    rp = sub.add_parser("replay", help="replay an environment's reference open loop (smoke test, picture)")
    rp.add_argument("env", nargs="?", default="rds_gym/LasaDraw-v0", help="environment id")
    rp.add_argument("--shape", help="LASA shape for LasaDraw (default GShape)")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--render", choices=("rgb_array", "human"), default="rgb_array")
    rp.add_argument("--out", help="PNG file for the last frame (rgb_array only)")
    rp.set_defaults(func=_replay)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["zoo"]:  # rl_zoo3.train's own arguments, passed on as they are
        from rds_gym.agents import zoo

        return _run(lambda: zoo.main(argv[1:]))
    args = parser.parse_args(argv)
    if getattr(args, "shapes", None) or getattr(args, "shape", None):
        from rds_gym.data import lasa

        given = list(getattr(args, "shapes", None) or []) + (
            [args.shape] if getattr(args, "shape", None) else []
        )
        # bench names its joint-space jobs by their task (its --help says so); select_jobs checks them.
        valid = (*lasa.NAMES, *(("JointReshape",) if args.command == "bench" else ()))
        unknown = [s for s in given if s not in valid]
        if unknown:
            parser.error(f"unknown LASA shape(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
    for name in ("timesteps", "episodes", "workers", "eval_freq", "save_freq", "every", "size"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            parser.error(f"--{name} must be a positive integer, got {value}")
    return _run(lambda: args.func(args))


def _run(command: Callable[[], int]) -> int:
    """``command()``'s exit status; the named errors as one line on stderr and status 2."""
    try:
        return int(command())
    except KeyboardInterrupt:
        print("rds-gym: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError, ConnectionError, ImportError) as exc:
        if os.environ.get("RDS_GYM_TRACEBACK"):
            raise
        print(f"rds-gym: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        import gymnasium

        if isinstance(exc, gymnasium.error.Error):
            print(f"rds-gym: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
