"""Command line: ``rds-gym reproduce EXPERIMENT`` (the paper) and ``rds-gym replay ENV``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

EXPERIMENTS = ("accuracy", "highdim", "spurious", "sparsity", "tf-sweep")


def _reproduce(args: argparse.Namespace) -> int:
    from threadpoolctl import threadpool_limits

    # GP matrices here are small (a few hundred points): BLAS threads only add contention.
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_experiments(args)


def _run_experiments(args: argparse.Namespace) -> int:
    from rds_gym.experiments import accuracy, highdim, sparsity, spurious, tf_sweep

    out = Path(args.out)

    def shapes_or(default: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(args.shapes) if args.shapes else default

    names = EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    figures = not args.no_figures
    for name in names:
        if name == "accuracy":
            accuracy.run(out, shapes=shapes_or(accuracy.lasa.SINGLE_NAMES), figures=figures)
        elif name == "highdim":
            highdim.run(out, figures=figures)
        elif name == "spurious":
            spurious.run(out, figures=figures)
        elif name == "sparsity":
            sparsity.run(out, shapes=shapes_or(sparsity.lasa.SINGLE_NAMES), figures=figures)
        elif name == "tf-sweep":
            tf_sweep.run(out, shapes=shapes_or(tf_sweep.lasa.SINGLE_NAMES), figures=figures)
        md = out / f"{name.replace('-', '_')}.md"
        if md.exists():
            print(md.read_text())
        print(f"[{name}] written to {out}/", flush=True)
    return 0


def _replay(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.envs.replay import replay_reference

    kwargs = {"shape": args.shape} if "LasaDraw" in args.env and args.shape else {}
    env = gym.make(args.env, render_mode=args.render, **kwargs)
    try:
        res = replay_reference(env, seed=args.seed)
    finally:
        env.close()
    print(
        f"{args.env} {kwargs.get('shape', '')}: {res.steps} steps, return {res.episode_return:.2f}, "
        f"success {res.is_success}, SEA {res.sea:.4g}, final distance {res.distance_to_goal:.3g}"
    )
    if res.frame is not None and args.out:
        import matplotlib.pyplot as plt

        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        plt.imsave(out, res.frame)
        print(f"frame written to {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rds-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="reproduce an experiment of the paper into results/paper/")
    rep.add_argument("experiment", choices=(*EXPERIMENTS, "all"))
    rep.add_argument("--out", default="results/paper", help="output directory (default: results/paper)")
    rep.add_argument(
        "--shapes", nargs="+", metavar="SHAPE", help="LASA shapes (default: the 26 single shapes)"
    )
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.set_defaults(func=_reproduce)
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
    args = parser.parse_args(argv)
    if getattr(args, "shapes", None):
        from rds_gym.data import lasa

        unknown = [s for s in args.shapes if s not in lasa.NAMES]
        if unknown:
            parser.error(f"unknown LASA shape(s) {', '.join(unknown)}; valid: {', '.join(lasa.SINGLE_NAMES)}")
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
