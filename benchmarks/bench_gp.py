"""Benchmark of :mod:`rds_gym.gp` against scikit-learn and against itself.

Run with ``python benchmarks/bench_gp.py [--quick] [--blas-threads N]``. Everything is
measured in this one process with ``timeit``; each compared pair of operations is timed
in *interleaved* repeats (A, B, A, B, ...) and the minimum over the repeats is kept, so
that load from other jobs hits both sides alike. Prints a table with PASS/FAIL against
each target and exits with status 1 if a target is missed.

Measured:

1. single-point ``predict`` at n=270, d=2, m=2 vs ``GaussianProcessRegressor.predict``
   on one point: (a) mean only, (b) mean and variance (``return_std=True``); (c) a ``(1, d)``
   query against a ``(d,)`` one (both must take the single-point fast path: ratio ~1);
2. batch ``predict`` (mean and variance) of 10^4 points at n=1000, vs a Python loop
   over single-point predictions (shows that the batch path is vectorised);
3. ``add`` of one point at n~1000 (1001..1000+20*repeats) vs (a) refitting our GP from
   scratch (refactorisation) and (b) a scikit-learn refit
   (``GaussianProcessRegressor(optimizer=None).fit``);
4. ``optimize_hyperparameters`` at n=270, d=2, m=2 with 3 restarts (wall time; the
   scikit-learn optimiser with 3 restarts on the equivalent kernel is shown for scale).
"""

from __future__ import annotations

import argparse
import sys
import timeit
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process.kernels import RBF, WhiteKernel  # noqa: E402
from sklearn.gaussian_process.kernels import ConstantKernel as C  # noqa: E402

from rds_gym.gp import GaussianProcess  # noqa: E402

SK2, ELL, SN2 = 2.0, 0.3, 1e-2


def paired_min(
    fns: list[tuple[Callable[[], object], int]], repeat: int
) -> list[float]:  # fmt: skip
    """Per-call time (s) of each ``(fn, number)``: min over interleaved repeats."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, (fn, number) in enumerate(fns):
            best[i] = min(best[i], timeit.timeit(fn, number=number) / number)
    return best


def make_data(n: int, d: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3.0, 3.0, (n, d))
    Y = np.column_stack([np.sin(X @ rng.standard_normal(d)) for _ in range(m)])
    return X, Y + 0.05 * rng.standard_normal((n, m))


def sklearn_gp() -> GaussianProcessRegressor:
    kernel = C(SK2, "fixed") * RBF(np.sqrt(ELL), "fixed")
    return GaussianProcessRegressor(kernel, alpha=SN2 + 1e-10, optimizer=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats / smaller loops")
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="BLAS threads (default 1: reproducible on shared machines; 0 = library default)",
    )
    args = parser.parse_args(argv)
    if args.blas_threads > 0:
        # Oversubscribed multithreaded OpenBLAS (other jobs on the same cores) makes
        # timings erratic by orders of magnitude; a fixed thread count keeps the
        # comparison fair (ours and scikit-learn share the same BLAS) and reproducible.
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=args.blas_threads, user_api="blas")
    print(f"BLAS threads: {args.blas_threads or 'library default'}; quick={args.quick}")
    rep = 3 if args.quick else 7
    # name, detail, value, target, kind ("ratio": >= target, "max_ratio" and "seconds": <= target)
    rows: list[tuple[str, str, float, float, str]] = []

    # (1) single-point predict, n=270, d=2, m=2
    X, Y = make_data(270, 2, 2, seed=0)
    ours = GaussianProcess(SK2, ELL, SN2).fit(X, Y)
    sk = sklearn_gp().fit(X, Y)
    q = np.array([0.3, -0.7])
    q2 = q[None, :]
    num = 300 if args.quick else 2000
    t_ours, t_sk, t_ours_v, t_sk_v, t_row, t_row_v = paired_min(
        [
            (lambda: ours.predict(q), num),
            (lambda: sk.predict(q2), num // 10),
            (lambda: ours.predict(q, return_var=True), num),
            (lambda: sk.predict(q2, return_std=True), num // 10),
            (lambda: ours.predict(q2), num),
            (lambda: ours.predict(q2, return_var=True), num),
        ],
        rep,
    )
    rows.append(
        ("1a single predict mean", f"{t_ours * 1e6:.1f} us vs sklearn {t_sk * 1e6:.1f} us",
         t_sk / t_ours, 10.0, "ratio")
    )  # fmt: skip
    rows.append(
        ("1b single predict mean+var", f"{t_ours_v * 1e6:.1f} us vs sklearn {t_sk_v * 1e6:.1f} us",
         t_sk_v / t_ours_v, 10.0, "ratio")
    )  # fmt: skip
    rows.append(
        ("1c (1, d) / (d,) query, mean", f"{t_row * 1e6:.1f} us vs {t_ours * 1e6:.1f} us",
         t_row / t_ours, 1.25, "max_ratio")
    )  # fmt: skip
    rows.append(
        ("1d (1, d) / (d,) query, m+var", f"{t_row_v * 1e6:.1f} us vs {t_ours_v * 1e6:.1f} us",
         t_row_v / t_ours_v, 1.25, "max_ratio")
    )  # fmt: skip

    # (2) batch predict of 10^4 points at n=1000
    X, Y = make_data(1000, 2, 2, seed=1)
    ours = GaussianProcess(SK2, ELL, SN2).fit(X, Y)
    Q = np.random.default_rng(2).uniform(-3.0, 3.0, (10_000, 2))
    Ql = Q[: 1000 if args.quick else len(Q)]

    def loop() -> None:
        for x in Ql:
            ours.predict(x, return_var=True)

    t_batch, t_loop = paired_min(
        [(lambda: ours.predict(Q, return_var=True), 1), (loop, 1)], 2 if args.quick else 3
    )
    t_loop *= len(Q) / len(Ql)
    rows.append(
        ("2  batch predict 1e4 @ n=1000", f"{t_batch * 1e3:.1f} ms vs loop {t_loop * 1e3:.0f} ms",
         t_loop / t_batch, 3.0, "ratio")
    )  # fmt: skip

    # (3) adding one point at n~1000
    base, per = 1000, 20
    X, Y = make_data(base + 1 + per * rep, 2, 2, seed=3)
    inc = GaussianProcess(SK2, ELL, SN2).fit(X[:base], Y[:base])
    inc.add(X[base], Y[base])  # the first add doubles the capacity (one-off O(n^2) copy)
    counter = iter(range(base + 1, len(X)))

    def add_one() -> None:
        i = next(counter)
        inc.add(X[i], Y[i])

    Xr, Yr = X[: base + 1], Y[: base + 1]
    refit = GaussianProcess(SK2, ELL, SN2)
    skr = sklearn_gp()
    t_add, t_refit, t_skfit = paired_min(
        [(add_one, per), (lambda: refit.fit(Xr, Yr), 2), (lambda: skr.fit(Xr, Yr), 2)], rep
    )
    rows.append(
        ("3a add vs our refit", f"{t_add * 1e6:.0f} us vs {t_refit * 1e3:.1f} ms",
         t_refit / t_add, 10.0, "ratio")
    )  # fmt: skip
    rows.append(
        ("3b add vs sklearn refit", f"{t_add * 1e6:.0f} us vs {t_skfit * 1e3:.1f} ms",
         t_skfit / t_add, 50.0, "ratio")
    )  # fmt: skip

    # (4) hyper-parameter optimisation, n=270, d=2, m=2, 3 restarts
    X, Y = make_data(270, 2, 2, seed=4)
    kern = C(1.0, (1e-4, 1e8)) * RBF(1.0, (1e-2, 1e4)) + WhiteKernel(0.1, (1e-6, 1e6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_opt, t_skopt = paired_min(
            [
                (lambda: GaussianProcess().optimize_hyperparameters(X, Y, 3, random_state=0), 1),
                (lambda: GaussianProcessRegressor(kern, n_restarts_optimizer=3, random_state=0).fit(X, Y), 1),
            ],
            2 if args.quick else 3,
        )  # fmt: skip
    rows.append(
        ("4  optimize_hyperparameters", f"{t_opt * 1e3:.0f} ms (sklearn {t_skopt * 1e3:.0f} ms)",
         t_opt, 1.0, "seconds")
    )  # fmt: skip

    failed = False
    print(f"{'benchmark':32s} {'detail':40s} {'value':>9s} {'target':>9s}  result")
    for name, detail, value, target, kind in rows:
        ok = value >= target if kind == "ratio" else value <= target
        failed |= not ok
        val = f"{value:8.3f}s" if kind == "seconds" else f"{value:8.2f}x"
        tgt = {"ratio": f">={target:g}x", "max_ratio": f"<={target:g}x", "seconds": f"<={target:g}s"}[kind]
        print(f"{name:32s} {detail:40s} {val:>9s} {tgt:>9s}  {'PASS' if ok else 'FAIL'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
