"""JointReshape's reference numbers: the success tolerance's measurement and the four reference scores.

Run from the repository root::

    python benchmarks/joint_reference.py --out results/joint/reference.md

1. **The success tolerance** (``rds_gym.envs.tasks.joint_reshape.GOAL_TOLERANCE``, how it is chosen is
   in that module's notes): the base DS runs demonstration 6's episode to the reference's end
   and then holds the goal for ``--hold-steps`` more steps, every action perturbed by i.i.d. Gaussian
   noise and clipped to the action box, at ``TOLERANCE_NOISE_STD`` (the initial exploration of the
   package's PPO configuration here) and at std 1 (stable-baselines3's default), over ``--seeds``
   noise seeds; the pooled distances to the goal over the holds give the 95th percentile (and the
   share of steps within the tolerance).
2. **The four reference agents' SEA (rad²) and success** on ``rds_gym/JointReshape-v0``, clean starts,
   through :func:`rds_gym.bench.evaluate.evaluate_agent` (:mod:`rds_gym.bench.joint_reference`):
   zero action, the unreshaped base DS, Linear+RDS fitted on the training demonstrations 0-2 (as the
   bench fits it), and the tracker of the scored demonstration; per start (seen 0-2, held-out 3-6)
   and their means.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from rds_gym.bench.joint_reference import hold_distances, reference_rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the markdown here (default: print only)")
    parser.add_argument("--hold-steps", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds of the hold (default 5)")
    args = parser.parse_args(argv)

    import rds_gym
    from rds_gym.envs.tasks.joint_reshape import GOAL_TOLERANCE, TOLERANCE_NOISE_STD

    t0 = time.perf_counter()
    lines = [
        "# JointReshape-v0: reference numbers",
        "",
        "Written by `python benchmarks/joint_reference.py --out results/joint/reference.md` (rds-gym "
        f"{rds_gym.__version__}).",
        "",
        "## Success tolerance",
        "",
        f"The base DS holding the goal for {args.hold_steps} steps after the reference of start 6 has "
        "ended, every action perturbed by i.i.d. Gaussian noise (clipped to the action box), "
        f"{args.seeds} noise seeds pooled; distance to the goal (rad):",
        "",
        "| noise std (action units) | median | 95th percentile | rounded up to 0.01 | share within "
        "`GOAL_TOLERANCE` |",
        "|---|---|---|---|---|",
    ]
    for sigma in sorted({1.0, TOLERANCE_NOISE_STD}, reverse=True):
        d = np.concatenate([hold_distances(sigma, args.hold_steps, seed) for seed in range(args.seeds)])
        q95 = float(np.quantile(d, 0.95))
        lines.append(
            f"| {sigma:.3f} | {np.median(d):.3f} | {q95:.3f} | {math.ceil(q95 * 100 - 1e-9) / 100:.2f} | "
            f"{np.mean(d <= GOAL_TOLERANCE):.1%} |"
        )
    lines += [
        "",
        f"`GOAL_TOLERANCE` = {GOAL_TOLERANCE:g} rad: the row of std {TOLERANCE_NOISE_STD:.3f} (see "
        "`rds_gym.envs.tasks.joint_reshape`).",
        "",
    ]
    rows = reference_rows()
    names = list(dict.fromkeys(r["agent"] for r in rows))
    demos = sorted({r["demo"] for r in rows})
    lines += [
        "## SEA (rad²) and success, clean starts",
        "",
        "| agent | "
        + " | ".join(f"{i} ({'seen' if i < 3 else 'held-out'})" for i in demos)
        + " | mean seen | mean held-out | mean all | success |",
        "|---" * (len(demos) + 5) + "|",
    ]
    for name in names:
        mine = {r["demo"]: r for r in rows if r["agent"] == name}
        sea = np.array([mine[i]["sea"] for i in demos])
        seen = np.array([mine[i]["split"] == "seen" for i in demos])
        succ = np.mean([mine[i]["success"] for i in demos])
        lines.append(
            f"| {name} | "
            + " | ".join(f"{v:.4f}" for v in sea)
            + f" | {sea[seen].mean():.4f} | {sea[~seen].mean():.4f} | {sea.mean():.4f} | {succ:.2f} |"
        )
    floor = np.mean([r["sea_floor"] for r in rows if r["agent"] == "zero"])
    lines += [
        "",
        f"SEA of a reference against its own 100-point sub-sample (the metric's floor): {floor:.2e} rad².",
        f"({time.perf_counter() - t0:.0f} s)",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
