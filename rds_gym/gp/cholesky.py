"""A Cholesky factor of ``K_SE + (sigma_n^2 + jitter) I`` that grows one training point at a time.

Jitter policy
-------------
``jitter`` (absolute) is added to the diagonal together with ``sigma_n^2``; it plays the role of
scikit-learn's ``alpha``. If the factorisation fails, or produces a pivot ``L_ii^2 <= 1e-14 *
(sigma_k^2 + sigma_n^2 + jitter)`` (numerically singular), it is retried with the jitter multiplied
by 10 -- the first retry uses at least ``1e-12 * (sigma_k^2 + sigma_n^2)`` so that ``jitter=0`` also
escalates -- as long as the jitter does not exceed ``1e-6 * (sigma_k^2 + sigma_n^2)`` (a configured
jitter above that cap is still tried once). The jitter actually used is :attr:`GrowingCholesky.jitter`;
if even the largest allowed jitter fails, :class:`numpy.linalg.LinAlgError` is raised and the factor
is left as it was.

Rank-one append
---------------
:meth:`GrowingCholesky.append` extends the factor by one row in ``O(n^2)`` (one triangular solve;
the factor is never copied: LAPACK works directly on the leading block of a preallocated buffer,
grown by capacity doubling). The new pivot is the Schur complement
``d^2 = sigma_n^2 + jitter + max(sigma_k^2 - l.l, 0)``: the bracket is the latent posterior variance
at the new input, non-negative in exact arithmetic, so clipping it only removes round-off (this is
what makes an exact duplicate point safe). If ``d^2`` is still below the pivot tolerance (duplicate
point with a negligible ``sigma_n^2 + jitter``), everything is refactorised with escalated jitter
(``O(n^3)``, rare).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack  # type: ignore[import-untyped]

__all__ = [
    "GrowingCholesky",
    "JITTER_MAX_REL",
    "JITTER_START_REL",
    "PIVOT_RTOL",
    "factorize_with_jitter",
    "next_jitter",
]

FloatArray = NDArray[np.float64]
# A function returning a fresh C-ordered (n, n) latent Gram matrix K_SE of the first n points.
LatentGram = Callable[[int], FloatArray]

# A pivot L_ii^2 below this fraction of the diagonal of K + (sigma_n^2 + jitter) I is numerically
# indistinguishable from zero: treat it as a failed factorisation.
PIVOT_RTOL = 1e-14
# First escalated jitter and largest allowed jitter, relative to sigma_k^2 + sigma_n^2.
JITTER_START_REL = 1e-12
JITTER_MAX_REL = 1e-6
# Up to this many right-hand sides, triangular solves are done column by column.
_PER_COLUMN_MAX_RHS = 16

_dpotrf = lapack.dpotrf
_dtrtrs = lapack.dtrtrs


def next_jitter(jitter: float, scale: float) -> float:
    """The next jitter of the escalation schedule (``scale = sigma_k^2 + sigma_n^2``)."""
    return max(10.0 * jitter, JITTER_START_REL * scale)


def factorize_with_jitter(
    latent_gram: LatentGram,
    n: int,
    signal_variance: float,
    noise_variance: float,
    jitter: float,
    escalate_first: bool = False,
) -> tuple[FloatArray, float]:
    """Lower Cholesky factor of ``K_SE + (sigma_n^2 + jitter) I``, escalating the jitter on failure.

    Parameters
    ----------
    latent_gram : callable
        ``latent_gram(n)`` returns a fresh C-ordered ``(n, n)`` matrix ``K_SE`` (it is overwritten).
    n : int
        Number of points.
    signal_variance, noise_variance : float
        ``sigma_k^2`` (the diagonal of ``K_SE``) and ``sigma_n^2``.
    jitter : float
        Starting jitter (or the last one tried, if ``escalate_first``).
    escalate_first : bool, default False
        Start from the next escalation step rather than from ``jitter``.

    Returns
    -------
    L : ndarray of shape (n, n)
        C-contiguous lower factor with a zero upper triangle.
    jitter : float
        The jitter used.

    Raises
    ------
    numpy.linalg.LinAlgError
        If even the largest allowed jitter fails.
    """
    scale = signal_variance + noise_variance
    max_jitter = JITTER_MAX_REL * scale
    tried = None
    if escalate_first:
        tried, jitter = jitter, next_jitter(jitter, scale)
    else:
        max_jitter = max(max_jitter, jitter)  # a configured jitter above the cap is tried
    while jitter <= max_jitter:
        K = latent_gram(n)
        K.flat[:: n + 1] += noise_variance + jitter
        # K is symmetric, so its transpose is a Fortran-ordered view LAPACK can factorise in
        # place; the upper factor of K.T is the lower factor of K.
        c, info = _dpotrf(K.T, lower=0, clean=1, overwrite_a=1)
        if info < 0:
            raise np.linalg.LinAlgError(f"dpotrf: illegal argument {-info}")
        if info == 0:
            L = c.T
            if np.min(np.diagonal(L)) ** 2 > PIVOT_RTOL * (scale + jitter):
                return np.ascontiguousarray(L), jitter
        tried, jitter = jitter, next_jitter(jitter, scale)
    raise np.linalg.LinAlgError(
        "Cholesky factorisation of K + (noise_variance + jitter) I failed"
        + ("" if tried is None else f" even with jitter={tried:.3g}")
        + f" (jitter limit {JITTER_MAX_REL:g} * (signal_variance + noise_variance)); "
        "the training inputs are numerically degenerate for these hyper-parameters "
        "(e.g. duplicate points with a negligible noise_variance)."
    )


class GrowingCholesky:
    """Lower Cholesky factor ``L`` of ``K_SE + (sigma_n^2 + jitter) I`` in a preallocated buffer.

    Parameters
    ----------
    signal_variance : float
        ``sigma_k^2``, the diagonal of the latent Gram matrix ``K_SE``.
    noise_variance : float
        ``sigma_n^2``.

    Attributes
    ----------
    n : int
        Number of rows of the current factor.
    capacity : int
        Rows the buffer holds before it must grow.
    jitter : float
        Jitter of the current factorisation.
    upper : ndarray
        ``L^T`` as a Fortran-ordered ``(n, n)`` view of the buffer's leading block, for LAPACK
        (read it again after every change: it is a new view each time).
    """

    def __init__(self, signal_variance: float, noise_variance: float) -> None:
        self.signal_variance = float(signal_variance)
        self.noise_variance = float(noise_variance)
        self.n = 0
        self.capacity = 0
        self.jitter = 0.0
        self._L = np.zeros((0, 0))
        self.upper = self._L.T

    @property
    def L(self) -> FloatArray:
        """Read-only view of the lower factor, shape ``(n, n)``."""
        v = self._L[: self.n, : self.n].view()
        v.flags.writeable = False  # a view into the live buffer: mutation would corrupt the model
        return v

    def _refresh(self) -> None:
        # L[:n, :] is C-contiguous, so its transpose is a Fortran-ordered (cap, n) array: LAPACK
        # sees L^T with leading dimension cap and solves with the leading n x n block, no copy.
        self.upper = self._L[: self.n, :].T

    def factorize(self, latent_gram: LatentGram, n: int, jitter: float) -> None:
        """Factorise the first ``n`` points from scratch (capacity becomes ``n``; unchanged on failure)."""
        L, used = factorize_with_jitter(latent_gram, n, self.signal_variance, self.noise_variance, jitter)
        # With capacity n the fresh factor itself becomes the buffer: no copy.
        self._L, self.n, self.capacity, self.jitter = L, n, n, used
        self._refresh()

    def reserve(self, capacity: int) -> None:
        """Grow the buffer to at least ``capacity`` rows (copies the current factor once)."""
        if capacity <= self.capacity:
            return
        L = np.zeros((capacity, capacity))
        L[: self.n, : self.n] = self._L[: self.n, : self.n]
        self._L, self.capacity = L, capacity
        self._refresh()

    def append(self, k: FloatArray, latent_gram: LatentGram) -> tuple[FloatArray, float] | None:
        """Add one point with latent cross-covariances ``k = K_SE(X, x)`` (n,), in ``O(n^2)``.

        The buffer must have room (:meth:`reserve`). ``latent_gram(n + 1)`` is called only when the
        new pivot is numerically zero and the factor is recomputed with escalated jitter.

        Returns
        -------
        (row, pivot) or None
            The new factor row ``L^{-1} k`` (n,) and its diagonal entry ``d``; ``None`` if the whole
            factor was recomputed (then every derived quantity must be recomputed too).

        Raises
        ------
        numpy.linalg.LinAlgError
            If the refactorisation fails even with the largest jitter; the factor is unchanged.
        """
        n = self.n
        if n == self.capacity:
            raise ValueError("GrowingCholesky.append: no room; call reserve() first")
        row = self.solve_lower(k)
        latent = self.signal_variance - float(row @ row)  # posterior latent variance at x, >= 0 exactly
        d2 = self.noise_variance + self.jitter + max(latent, 0.0)
        if d2 <= PIVOT_RTOL * (self.signal_variance + self.noise_variance + self.jitter):
            # Numerically a duplicate that the current jitter cannot regularise: refactorise
            # everything with escalated jitter (raises, unchanged, on failure).
            L, jitter = factorize_with_jitter(
                latent_gram,
                n + 1,
                self.signal_variance,
                self.noise_variance,
                self.jitter,
                escalate_first=True,
            )
            self._L[: n + 1, : n + 1] = L
            self.jitter = jitter
            self.n = n + 1
            self._refresh()
            return None
        dd = math.sqrt(d2)
        self._L[n, :n] = row
        self._L[n, n] = dd
        self.n = n + 1
        self._refresh()
        return row, dd

    # ----------------------------------------------------------------- solves
    def solve_lower(self, b: FloatArray, n: int | None = None) -> FloatArray:
        """``L^{-1} b`` for a vector ``b`` (with the leading ``n`` rows of the factor, default all)."""
        upper = self.upper if n is None else self._L[:n, :].T
        z, info = _dtrtrs(upper, b, 0, 1)  # positional args: less call overhead
        if info:
            raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
        return z

    def solve_upper(self, b: FloatArray, n: int | None = None) -> FloatArray:
        """``L^{-T} b`` for a vector ``b`` (with the leading ``n`` rows of the factor, default all)."""
        upper = self.upper if n is None else self._L[:n, :].T
        z, info = _dtrtrs(upper, b, 0, 0)
        if info:
            raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
        return z

    def solve_columns(self, B: FloatArray, lower: bool) -> FloatArray:
        """``L^{-1} B`` (``lower``) or ``L^{-T} B`` for every column of an ``(n, m)`` matrix.

        A few right-hand sides are solved one by one (TRSV-like): OpenBLAS' multithreaded TRSM is
        erratically slow (up to ~30x) for 2-3 columns against a large factor.
        """
        trans = 1 if lower else 0
        m = B.shape[1]
        if m > _PER_COLUMN_MAX_RHS:
            Z, info = _dtrtrs(self.upper, B, lower=0, trans=trans)
            if info:
                raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
            return Z
        Z = np.empty(B.shape)
        for j in range(m):
            z, info = _dtrtrs(self.upper, B[:, j], lower=0, trans=trans)
            if info:
                raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
            Z[:, j] = z
        return Z

    def solve_lower_inplace(self, B: FloatArray) -> FloatArray:
        """``L^{-1} B`` for a Fortran-ordered ``(n, b)`` matrix, overwriting ``B`` (one TRSM)."""
        V, info = _dtrtrs(self.upper, B, lower=0, trans=1, overwrite_b=1)
        if info:
            raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
        return V

    def log_det(self) -> float:
        """``log det(L L^T) / 2 = sum(log diag L)``."""
        return float(np.sum(np.log(np.diagonal(self._L[: self.n, : self.n]))))
