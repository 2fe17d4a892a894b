"""Which OpenBLAS kernel numpy and scipy run, and a digest of BLAS results that depend on it.

Usage: ``OPENBLAS_CORETYPE=Haswell python .ci/blas_probe.py`` prints one JSON line: the kernel each
OpenBLAS library reports (threadpoolctl), and a SHA-256 prefix of a GEMM, a Cholesky factor and a
solve. Exits 1 if a library reports a kernel other than the one ``OPENBLAS_CORETYPE`` asked for
(the setting had no effect, so a CI run under it would prove nothing). Different kernels sum in
different orders (FMA or not, block sizes), so the digests differ in the last bits between them.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys

import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_info, threadpool_limits


def probe() -> dict:
    """The requested kernel, the kernels the loaded OpenBLAS libraries report, and the digest."""
    rng = np.random.default_rng(0)
    A = rng.standard_normal((301, 301))
    with threadpool_limits(limits=1, user_api="blas"):
        G = A @ A.T + 301.0 * np.eye(301)  # numpy's OpenBLAS: DGEMM / DSYRK
        L = scipy.linalg.cholesky(G, lower=True)  # scipy's OpenBLAS: DPOTRF
        x = scipy.linalg.solve(G, A[:, 0], assume_a="pos")
    libs = [
        {"library": os.path.basename(i["filepath"]), "architecture": i.get("architecture")}
        for i in threadpool_info()
        if i.get("internal_api") == "openblas"
    ]
    digest = hashlib.sha256(G.tobytes() + L.tobytes() + x.tobytes()).hexdigest()[:16]
    return {"requested": os.environ.get("OPENBLAS_CORETYPE"), "openblas": libs, "digest": digest}


def main() -> int:
    out = probe()
    print(json.dumps(out))
    want = out["requested"]
    if not out["openblas"]:
        print("blas_probe: no OpenBLAS loaded: OPENBLAS_CORETYPE cannot change anything", file=sys.stderr)
        return 1
    if want:
        wrong = [lib for lib in out["openblas"] if str(lib["architecture"]).lower() != want.lower()]
        if wrong:
            print(f"blas_probe: OPENBLAS_CORETYPE={want} had no effect on {wrong}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
