"""Speed of the RDS layer, measured in one process (ratios against baselines run alongside).

1. Single-point ``RDS.reshaping_input(x)`` (input checks included) at n = 270 training points
   (a Table I model: 3 LASA demonstrations x 90 points) vs scikit-learn's
   ``GaussianProcessRegressor.predict`` on one point with the same kernel: target >= 10x.
2. The whole ``rds-gym reproduce accuracy`` computation (26 shapes × 7 methods, SEDS training included,
   no figures): target < 300 s (the issue's 5 minutes).

Usage: ``python benchmarks/bench_rds.py [--quick]`` (``--quick`` times 3 shapes and scales up).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

from rds_gym.data import lasa
from rds_gym.experiments import accuracy


def best_of(fn, number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    with threadpool_limits(limits=1, user_api="blas"):
        res = accuracy.reproduce_shape("GShape", keep_model=True)
        model = res.model
        gp = model.gp_
        X, Y = np.asarray(gp.X_train_), np.asarray(gp.Y_train_)
        kernel = ConstantKernel(gp.signal_variance, "fixed") * RBF(
            np.sqrt(gp.squared_length_scale), "fixed"
        ) + WhiteKernel(gp.noise_variance, "fixed")
        sk = GaussianProcessRegressor(kernel, optimizer=None).fit(X, Y)
        x = X[17] + 0.3
        np.testing.assert_allclose(model.reshaping_input(x), sk.predict(x[None])[0], rtol=1e-6, atol=1e-8)
        t_ours = best_of(lambda: model.reshaping_input(x), 2000)
        t_sk = best_of(lambda: sk.predict(x[None]), 200)
        ratio = t_sk / t_ours
        rows.append(
            (f"u(x) single point, n={len(X)}", f"{t_ours * 1e6:.1f} us vs sklearn {t_sk * 1e6:.1f} us",
             f"{ratio:.1f}x", ">=10x", ratio >= 10)
        )  # fmt: skip

        shapes = lasa.SINGLE_NAMES[:3] if args.quick else lasa.SINGLE_NAMES
        with tempfile.TemporaryDirectory() as tmp:
            t = timeit.default_timer()
            accuracy.run(Path(tmp), shapes=shapes, figures=False)
            elapsed = (timeit.default_timer() - t) * len(lasa.SINGLE_NAMES) / len(shapes)
        label = "reproduce accuracy (26 shapes, 7 methods)" + (" est. from 3" if args.quick else "")
        rows.append((label, f"{elapsed:.1f} s", f"{elapsed:.1f}s", "<300s", elapsed < 300))
    print(f"{'benchmark':<38} {'detail':<34} {'value':>8} {'target':>7}  result")
    for name, detail, value, target, ok in rows:
        print(f"{name:<38} {detail:<34} {value:>8} {target:>7}  {'PASS' if ok else 'FAIL'}")
    return 0 if all(r[4] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
