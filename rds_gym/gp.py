"""Exact Gaussian-process regression for the RDS reshaping controller.

This module implements the GP of Section III of Saveriano & Lee, "Incremental
skill learning of stable dynamical systems" (IROS 2018): ``n`` independent GPs,
one per output dimension, that share one squared-exponential kernel (paper,
Eq. ``se_rbf``)::

    k(x_i, x_j) = sigma_k^2 * exp(-||x_i - x_j||^2 / (2 l)) + sigma_n^2 * delta(x_i, x_j)

Parametrisation
---------------
* ``signal_variance`` is the paper's ``sigma_k^2``.
* ``length_scale`` is the paper's ``l``. Note that ``l`` divides the *squared*
  distance, i.e. it is a **squared** length scale: the equivalent scikit-learn
  kernel is ``ConstantKernel(sigma_k^2) * RBF(length_scale=sqrt(l)) +
  WhiteKernel(sigma_n^2)``.
* ``noise_variance`` is the paper's ``sigma_n^2``. The ``delta`` term is read as
  observation noise (a Kronecker delta over *training samples*, like
  scikit-learn's ``WhiteKernel``): the training covariance is
  ``K_SE(X, X) + sigma_n^2 I`` -- counted once, on the diagonal -- while
  cross-covariances ``k(x*, X)`` contain the SE part only. (Reading ``delta``
  literally as equality of coordinates would make duplicated demonstration
  points perfectly correlated and the covariance matrix singular.)

Because all outputs share the kernel and the hyper-parameters, a single
Cholesky factor ``L`` of ``K_SE(X, X) + (sigma_n^2 + jitter) I`` serves every
output; the weights ``alpha = (K + sigma_n^2 I)^{-1} Y`` are an ``(n, m)``
matrix.

Numerical safeguards
--------------------
* **Jitter.** ``jitter`` (default ``1e-10``, absolute) is added to the diagonal
  together with ``sigma_n^2``; it plays the role of scikit-learn's ``alpha``.
  If the Cholesky factorisation fails, or produces a pivot ``L_ii^2 <=
  1e-14 * (sigma_k^2 + sigma_n^2 + jitter)`` (numerically singular), it is
  retried with the jitter multiplied by 10 -- the first retry uses at least
  ``1e-12 * (sigma_k^2 + sigma_n^2)`` so that ``jitter=0`` also escalates -- as
  long as the jitter does not exceed ``1e-6 * (sigma_k^2 + sigma_n^2)``. The
  jitter actually used is stored in ``jitter_``; if even the largest allowed
  jitter fails, :class:`numpy.linalg.LinAlgError` is raised.
* **Incremental updates.** :meth:`GaussianProcess.add` extends the factor by
  one row in ``O(n^2)`` (two triangular solves; the factor is never copied:
  LAPACK works directly on the leading block of a preallocated buffer). The new
  pivot is the Schur complement
  ``d^2 = sigma_n^2 + jitter_ + max(sigma_k^2 - l.l, 0)``: the bracket is the
  latent posterior variance at the new input, which is non-negative in exact
  arithmetic, so clipping it only removes round-off (this is what makes an
  exact duplicate point safe). If ``d^2`` is still below the pivot tolerance
  above (duplicate point with a negligible ``sigma_n^2 + jitter_``), the
  factor is recomputed from scratch with escalated jitter (``O(n^3)``, rare)
  following the same schedule as :meth:`GaussianProcess.fit`; on failure the
  model is left unchanged and ``LinAlgError`` is raised.

Not-fitted models raise :class:`NotFittedError`, a subclass of both
``ValueError`` and ``AttributeError`` (as in scikit-learn), so ``hasattr(gp,
"L_")`` is ``False`` before fitting.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack
from scipy.optimize import minimize

__all__ = ["GaussianProcess", "NotFittedError", "squared_exponential"]

FloatArray = NDArray[np.float64]

# A pivot L_ii^2 below this fraction of the diagonal of K + (sigma_n^2 + jitter) I
# is numerically indistinguishable from zero: treat it as a failed factorisation.
_PIVOT_RTOL = 1e-14
# First escalated jitter and largest allowed jitter, relative to sigma_k^2 + sigma_n^2.
_JITTER_START_REL = 1e-12
_JITTER_MAX_REL = 1e-6
# Batch prediction works on row blocks of about this many kernel entries (2 MiB):
# cache-resident blocks make the elementwise passes and the TRSM markedly faster.
_BLOCK_ENTRIES = 1 << 18
_MIN_BLOCK_ROWS = 64
# Up to this many outputs, triangular solves are done column by column.
_PER_COLUMN_MAX_RHS = 16
# Default L-BFGS-B box for (sigma_k^2, l, sigma_n^2): covers data in metres as well
# as in millimetres and mm/s (sigma_k up to 1e4 mm/s, sqrt(l) up to 1e4 mm).
_DEFAULT_BOUNDS = ((1e-4, 1e8), (1e-4, 1e8), (1e-6, 1e6))
_LOG_2PI = math.log(2.0 * math.pi)

_dpotrf = lapack.dpotrf
_dpotri = lapack.dpotri
_dtrtrs = lapack.dtrtrs


class NotFittedError(ValueError, AttributeError):
    """Raised when a :class:`GaussianProcess` is used before :meth:`~GaussianProcess.fit`."""


def _check_hyperparameter(name: str, value: Any, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and positive."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    bound_ok = v >= 0.0 if allow_zero else v > 0.0
    if not (math.isfinite(v) and bound_ok):
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {rel}, got {value!r}")
    return v


def _as_2d_float(A: ArrayLike, name: str) -> FloatArray:
    A = np.asarray(A, dtype=np.float64)
    if A.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array of shape (n_samples, n_features), got shape {A.shape}")
    return A


def _sq_dists(A: FloatArray, B: FloatArray) -> FloatArray:
    """Pairwise squared Euclidean distances, (Na, d), (Nb, d) -> (Na, Nb).

    Uses ``|a|^2 + |b|^2 - 2 a.b`` (one matrix product). Both sets are first shifted
    by the mean of ``B``: distances are translation invariant, and centring shrinks
    the norms, hence the cancellation error of the expansion. Round-off negatives
    are clipped to 0.
    """
    shift = B.mean(axis=0) if B.shape[0] else np.zeros(B.shape[1])
    Ac = A - shift
    Bc = B - shift
    D = Ac @ Bc.T
    D *= -2.0
    D += np.einsum("ij,ij->i", Ac, Ac)[:, None]
    D += np.einsum("ij,ij->i", Bc, Bc)[None, :]
    np.maximum(D, 0.0, out=D)
    return D


def squared_exponential(
    A: ArrayLike, B: ArrayLike, signal_variance: float, length_scale: float
) -> FloatArray:
    """Squared-exponential covariance ``sigma_k^2 exp(-||a - b||^2 / (2 l))``.

    This is the SE part of the paper's kernel, without the noise term.

    Parameters
    ----------
    A : array_like of shape (Na, d)
    B : array_like of shape (Nb, d)
    signal_variance : float
        ``sigma_k^2`` (> 0).
    length_scale : float
        The paper's ``l`` (> 0): a *squared* length scale dividing the squared
        distance (scikit-learn's RBF ``length_scale`` equals ``sqrt(l)``).

    Returns
    -------
    ndarray of shape (Na, Nb)
    """
    sk2 = _check_hyperparameter("signal_variance", signal_variance)
    ell = _check_hyperparameter("length_scale", length_scale)
    A = _as_2d_float(A, "A")
    B = _as_2d_float(B, "B")
    if A.shape[1] != B.shape[1]:
        raise ValueError(f"A and B must have the same number of features, got {A.shape[1]} and {B.shape[1]}")
    K = _sq_dists(A, B)
    K *= -0.5 / ell
    np.exp(K, out=K)
    K *= sk2
    return K


class GaussianProcess:
    """Multi-output GP regressor with the paper's squared-exponential kernel.

    All outputs are modelled as independent GPs that share the kernel
    ``k(x_i, x_j) = sigma_k^2 exp(-||x_i - x_j||^2 / (2 l)) + sigma_n^2 delta_ij``,
    so one Cholesky factor serves every output. ``length_scale`` is the paper's
    ``l``, a **squared** length scale (scikit-learn ``RBF(length_scale=sqrt(l))``).
    See the module docstring for the jitter policy and the incremental update.

    Parameters
    ----------
    signal_variance : float, default 1.0
        ``sigma_k^2`` (finite, > 0).
    length_scale : float, default 1.0
        ``l`` (finite, > 0), squared length scale.
    noise_variance : float, default 0.1
        ``sigma_n^2`` (finite, > 0), observation-noise variance.
    jitter : float, default 1e-10
        Extra constant (finite, >= 0) added to the diagonal for numerical
        stability; escalated automatically if the factorisation fails.

    Attributes
    ----------
    X_train_ : ndarray of shape (n, d)
        Training inputs (read-only view).
    Y_train_ : ndarray of shape (n, m) or (n,)
        Training targets, with the shape they were given in (read-only view).
    L_ : ndarray of shape (n, n)
        Lower Cholesky factor of ``K_SE(X, X) + (sigma_n^2 + jitter_) I``
        (read-only view into a preallocated buffer).
    alpha_ : ndarray of shape (n, m) or (n,)
        ``(K + (sigma_n^2 + jitter_) I)^{-1} Y`` (same shape convention as ``Y_train_``).
    n_train_ : int
        Number of training points.
    jitter_ : float
        Jitter actually used by the current factorisation.

    Notes
    -----
    The hyper-parameters are copied at :meth:`fit` time: changing them afterwards
    (e.g. with :meth:`set_params`) has no effect until the next ``fit``.
    Internal buffers grow by capacity doubling in :meth:`add`, so after adding
    to a model fitted on ``n`` points the factor may occupy up to ``(2n)^2``
    doubles. Instances are not safe to mutate concurrently from several threads.
    """

    def __init__(
        self,
        signal_variance: float = 1.0,
        length_scale: float = 1.0,
        noise_variance: float = 0.1,
        jitter: float = 1e-10,
    ) -> None:
        self.signal_variance = _check_hyperparameter("signal_variance", signal_variance)
        self.length_scale = _check_hyperparameter("length_scale", length_scale)
        self.noise_variance = _check_hyperparameter("noise_variance", noise_variance)
        self.jitter = _check_hyperparameter("jitter", jitter, allow_zero=True)
        self._n = 0
        self._fitted = False

    # ------------------------------------------------------------------ params
    def get_params(self, deep: bool = True) -> dict[str, float]:
        """Return the hyper-parameters as a dict (scikit-learn style)."""
        return {
            "signal_variance": self.signal_variance,
            "length_scale": self.length_scale,
            "noise_variance": self.noise_variance,
            "jitter": self.jitter,
        }

    def set_params(self, **params: float) -> GaussianProcess:
        """Set hyper-parameters (validated); they take effect at the next :meth:`fit`."""
        for key, value in params.items():
            if key not in ("signal_variance", "length_scale", "noise_variance", "jitter"):
                raise ValueError(f"invalid parameter {key!r} for GaussianProcess")
            setattr(self, key, _check_hyperparameter(key, value, allow_zero=key == "jitter"))
        return self

    def __repr__(self) -> str:
        p = self.get_params()
        args = ", ".join(f"{k}={v!r}" for k, v in p.items())
        return f"{type(self).__name__}({args})"

    # -------------------------------------------------------- fitted attributes
    def _check_fitted(self) -> None:
        if not self._fitted:
            raise NotFittedError("This GaussianProcess is not fitted yet; call fit(X, Y) or add(x, y) first.")

    @staticmethod
    def _readonly(a: FloatArray) -> FloatArray:
        v = a.view()
        v.flags.writeable = False  # views into live buffers: mutation would corrupt the model
        return v

    @property
    def X_train_(self) -> FloatArray:
        self._check_fitted()
        return self._readonly(self._X[: self._n])

    @property
    def Y_train_(self) -> FloatArray:
        self._check_fitted()
        Y = self._Y[: self._n]
        return self._readonly(Y[:, 0] if self._y_1d else Y)

    @property
    def L_(self) -> FloatArray:
        self._check_fitted()
        return self._readonly(self._L[: self._n, : self._n])

    @property
    def alpha_(self) -> FloatArray:
        self._check_fitted()
        a = self._alpha[: self._n]
        return self._readonly(a[:, 0] if self._y_1d else a)

    @property
    def n_train_(self) -> int:
        self._check_fitted()
        return self._n

    # ------------------------------------------------------------- validation
    def _validate_hyperparameters(self) -> None:
        for key in ("signal_variance", "length_scale", "noise_variance"):
            _check_hyperparameter(key, getattr(self, key))
        _check_hyperparameter("jitter", self.jitter, allow_zero=True)

    @staticmethod
    def _validate_xy(X: ArrayLike, Y: ArrayLike) -> tuple[FloatArray, FloatArray, bool]:
        X = _as_2d_float(X, "X")
        Y = np.asarray(Y, dtype=np.float64)
        if X.shape[0] == 0:
            raise ValueError("X is empty: at least one training sample is required")
        if X.shape[1] == 0:
            raise ValueError("X has no features: at least one input dimension is required")
        if Y.ndim not in (1, 2):
            raise ValueError(f"Y must be 1-D (n,) or 2-D (n, m), got shape {Y.shape}")
        if Y.shape[0] != X.shape[0]:
            raise ValueError(
                f"X and Y have inconsistent numbers of samples: X has {X.shape[0]}, Y has {Y.shape[0]}"
            )
        if Y.ndim == 2 and Y.shape[1] == 0:
            raise ValueError("Y has no output columns: at least one output is required")
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinity")
        if not np.isfinite(Y).all():
            raise ValueError("Y contains NaN or infinity")
        y_1d = Y.ndim == 1
        return X, (Y[:, None] if y_1d else Y), y_1d

    # ------------------------------------------------------------ factorisation
    def _next_jitter(self, jitter: float) -> float:
        return max(10.0 * jitter, _JITTER_START_REL * (self._sk2 + self._sn2))

    def _factorize(self, n: int, jitter: float, escalate_first: bool = False) -> tuple[FloatArray, float]:
        """Cholesky of the first ``n`` training points, escalating the jitter.

        Starts from ``jitter`` (or from the next escalation step if ``escalate_first``).
        Returns a fresh C-ordered ``(n, n)`` lower factor (upper part zeroed) and the
        jitter used. Does not modify the model, so a failure leaves it intact.
        """
        scale = self._sk2 + self._sn2
        max_jitter = _JITTER_MAX_REL * scale
        tried = None
        if escalate_first:
            tried, jitter = jitter, self._next_jitter(jitter)
        else:
            max_jitter = max(max_jitter, jitter)  # a configured jitter above the cap is tried
        Xc = self._Xc[:n]
        h = self._A[:n, self._d]
        while jitter <= max_jitter:
            # Exponent log(sk2) - |xi - xj|^2 / (2 l) = xi.xj / l + h_i + h_j (centred x).
            K = Xc @ Xc.T
            K *= 1.0 / self._ell
            K += h[:, None]
            K += h[None, :]
            self._exp_kernel(K)
            K.flat[:: n + 1] += self._sn2 + jitter
            # K is symmetric, so its transpose is a Fortran-ordered view LAPACK can
            # factorise in place; the upper factor of K.T is the lower factor of K.
            c, info = _dpotrf(K.T, lower=0, clean=1, overwrite_a=1)
            if info < 0:
                raise np.linalg.LinAlgError(f"dpotrf: illegal argument {-info}")
            if info == 0:
                L = c.T
                if np.min(np.diagonal(L)) ** 2 > _PIVOT_RTOL * (scale + jitter):
                    return np.ascontiguousarray(L), jitter
            tried, jitter = jitter, self._next_jitter(jitter)
        raise np.linalg.LinAlgError(
            "Cholesky factorisation of K + (noise_variance + jitter) I failed"
            + ("" if tried is None else f" even with jitter={tried:.3g}")
            + f" (jitter limit {_JITTER_MAX_REL:g} * (signal_variance + noise_variance)); "
            "the training inputs are numerically degenerate for these hyper-parameters "
            "(e.g. duplicate points with a negligible noise_variance)."
        )

    def _solve_columns(self, B: FloatArray, trans: int) -> FloatArray:
        """Solve ``L z = b`` (trans=1) or ``L^T z = b`` (trans=0) for every column of B.

        A few right-hand sides are solved one by one (TRSV-like): OpenBLAS' multithreaded
        TRSM is erratically slow (up to ~30x) for 2-3 columns against a large factor.
        """
        m = B.shape[1]
        if m > _PER_COLUMN_MAX_RHS:
            Z, info = _dtrtrs(self._Lt, B, lower=0, trans=trans)
            if info:
                raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
            return Z
        Z = np.empty(B.shape)
        for j in range(m):
            z, info = _dtrtrs(self._Lt, B[:, j], lower=0, trans=trans)
            if info:
                raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
            Z[:, j] = z
        return Z

    def _refresh_views(self) -> None:
        # Cached n-dependent views used by the hot paths (predict, add).
        n = self._n
        # L[:n, :] is C-contiguous, so its transpose is a Fortran-ordered (cap, n) array:
        # LAPACK sees L^T with leading dimension cap, and can solve with the leading
        # n x n block of the buffer without copying it.
        self._Lt = self._L[:n, :].T
        self._A_v = self._A[:n]
        self._alpha_v = self._alpha[:n]

    def _allocate(self, cap: int, d: int, m: int) -> None:
        self._cap = cap
        self._X = np.zeros((cap, d))  # inputs as given
        self._Xc = np.zeros((cap, d))  # centred: X - offset
        # Augmented rows [(x - offset) / l, h(x), 1] with h(x) = 0.5 log(sk2) - |x - offset|^2 / (2 l),
        # so that the kernel exponent log(sk2) - |x - q|^2 / (2 l) for all training x is a
        # single product A @ [q - offset, 1, h(q)] (one GEMV/GEMM, no extra passes).
        self._A = np.zeros((cap, d + 2))
        self._A[:, d + 1] = 1.0
        self._Y = np.zeros((cap, m))
        self._beta = np.zeros((cap, m))  # L^{-1} Y
        self._alpha = np.zeros((cap, m))  # L^{-T} L^{-1} Y

    def _store_input(self, i: int, x: FloatArray) -> None:
        xc = x - self._offset
        self._X[i] = x
        self._Xc[i] = xc
        self._A[i, : self._d] = xc * (1.0 / self._ell)
        self._A[i, self._d] = self._h_of(float(xc @ xc))

    def _grow(self) -> None:
        """Double the buffer capacity (amortised O(n) copy per added point)."""
        n, cap = self._n, self._cap
        old = (self._X, self._Xc, self._A, self._Y, self._beta, self._alpha)
        self._allocate(max(2 * cap, 4), self._d, self._m)
        new = (self._X, self._Xc, self._A, self._Y, self._beta, self._alpha)
        for a_new, a_old in zip(new, old, strict=True):
            a_new[:n] = a_old[:n]
        L = np.zeros((self._cap, self._cap))
        L[:n, :n] = self._L[:n, :n]
        self._L = L
        self._refresh_views()

    def _exp_kernel(self, E: FloatArray) -> FloatArray:
        """In place: exponent ``log(sk2) - D / (2 l)`` -> kernel value ``sk2 exp(-D / (2 l))``.

        Clipping the exponent at ``log(sk2)`` is clipping round-off negatives of ``D`` to 0.
        """
        np.minimum(E, self._log_sk2, out=E)
        np.exp(E, out=E)
        return E

    def _h_of(self, qq: float | FloatArray) -> float | FloatArray:
        """``0.5 log(sk2) - qq / (2 l)`` for squared centred norms ``qq``."""
        return 0.5 * self._log_sk2 - (0.5 / self._ell) * qq

    def _augment(self, qc: FloatArray) -> FloatArray:
        """Augmented centred query ``[qc, 1, h(qc)]``; raises on non-finite input."""
        d = self._d
        qa = np.empty(d + 2)
        qa[:d] = qc
        qq = float(qc @ qc)
        if not math.isfinite(qq):  # NaN/inf in the input propagate into |qc|^2: a free check
            raise ValueError("X contains NaN or infinity (or values too large to square)")
        qa[d] = 1.0
        qa[d + 1] = self._h_of(qq)
        return qa

    def _kernel_vector(self, qa: FloatArray) -> FloatArray:
        """SE kernel ``k(X, q)`` (n,) for one augmented query (see :meth:`_augment`)."""
        return self._exp_kernel(self._A_v @ qa)

    def _kernel_rows(self, Qc: FloatArray) -> FloatArray:
        """SE kernel ``K(Q, X)`` of shape (b, n) for centred queries: one GEMM + 2 passes."""
        b, d = Qc.shape
        Qa = np.empty((b, d + 2))
        Qa[:, :d] = Qc
        Qa[:, d] = 1.0
        Qa[:, d + 1] = self._h_of(np.einsum("ij,ij->i", Qc, Qc))
        return self._exp_kernel(Qa @ self._A_v.T)

    # -------------------------------------------------------------------- fit
    def fit(self, X: ArrayLike, Y: ArrayLike) -> GaussianProcess:
        """Fit the GP to training data with the current hyper-parameters.

        Parameters
        ----------
        X : array_like of shape (n, d)
        Y : array_like of shape (n, m) or (n,)
            A 1-D ``Y`` is treated as ``m = 1``; :meth:`predict` then returns 1-D means.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            On malformed or non-finite input.
        numpy.linalg.LinAlgError
            If the factorisation fails even with the maximal jitter (see module docs);
            the model is then left unfitted.
        """
        self._validate_hyperparameters()
        X, Y, y_1d = self._validate_xy(X, Y)
        n, d = X.shape
        m = Y.shape[1]
        self._fitted = False  # stays False if the factorisation below raises
        self._sk2 = self.signal_variance
        self._ell = self.length_scale
        self._sn2 = self.noise_variance
        self._log_sk2 = math.log(self._sk2)
        self._d, self._m, self._y_1d = d, m, y_1d
        self._allocate(n, d, m)
        self._n = n
        self._X[:] = X
        # Fixed shift for the norm expansion of squared distances (reduces cancellation).
        self._offset = X.mean(axis=0)
        np.subtract(X, self._offset, out=self._Xc)
        np.multiply(self._Xc, 1.0 / self._ell, out=self._A[:, :d])
        self._A[:, d] = self._h_of(np.einsum("ij,ij->i", self._Xc, self._Xc))
        self._Y[:] = Y
        # With capacity n the factor itself becomes the L buffer: no copy.
        self._L, self.jitter_ = self._factorize(n, self.jitter)
        self._refresh_views()
        self._beta[:] = self._solve_columns(self._Y, trans=1)
        self._alpha[:] = self._solve_columns(self._beta, trans=0)
        self._fitted = True
        return self

    # -------------------------------------------------------------------- add
    def add(self, x: ArrayLike, y: ArrayLike) -> GaussianProcess:
        """Add one training point, extending the Cholesky factor in ``O(n^2)``.

        The new factor row is ``l = L^{-1} k(X, x)`` with pivot
        ``d = sqrt(sigma_n^2 + jitter_ + max(sigma_k^2 - l.l, 0))``. ``alpha_`` is
        then updated by triangular solves with the bordering identity of the new
        inverse: with ``w = L^{-T} l = (K + sigma_n^2 I)^{-1} k`` (one back
        substitution shared by all outputs) and ``a = (y - k.alpha) / d^2``,
        ``alpha_new = [alpha - w a^T; a^T]``, i.e. ``O(n^2 + n m)`` in total. (Measured
        over 1500 successive adds, the deviation from a batch ``fit`` is the same as
        when ``alpha`` is recomputed by ``m`` full back substitutions, at a third of
        the cost for ``m = 2``.) Buffers grow by capacity doubling. See the module
        docstring for the handling of numerically duplicate points.

        Parameters
        ----------
        x : array_like of shape (d,) or (1, d)
        y : array_like of shape (m,) or (1, m), or a scalar when ``m == 1``
            On an unfitted model, ``add`` is ``fit`` on one point: a scalar ``y``
            then means 1-D targets, a ``(m,)`` vector means ``m`` outputs.

        Returns
        -------
        self
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if not self._fitted:
            if x.ndim not in (1, 2) or (x.ndim == 2 and x.shape[0] != 1):
                raise ValueError(f"x must have shape (d,) or (1, d), got {x.shape}")
            if y.ndim > 2 or (y.ndim == 2 and y.shape[0] != 1):
                raise ValueError(f"y must be a scalar or have shape (m,) or (1, m), got {y.shape}")
            return self.fit(x.reshape(1, -1), y.reshape(1) if y.ndim == 0 else y.reshape(1, -1))
        d, m = self._d, self._m
        if x.shape not in ((d,), (1, d)):
            raise ValueError(f"x must have shape ({d},) or (1, {d}), got {x.shape}")
        if y.size != m or y.ndim > 2 or (y.ndim == 2 and y.shape[0] != 1):
            raise ValueError(f"y must have {m} value(s) (shape ({m},) or (1, {m})), got {y.shape}")
        x = x.reshape(d)
        y = y.reshape(m)
        if not np.isfinite(x).all():
            raise ValueError("x contains NaN or infinity")
        if not np.isfinite(y).all():
            raise ValueError("y contains NaN or infinity")

        n = self._n
        if n == self._cap:
            self._grow()
        k = self._kernel_vector(self._augment(x - self._offset))
        row, info = _dtrtrs(self._Lt, k, lower=0, trans=1, overwrite_b=1)
        if info:
            raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
        latent = self._sk2 - float(row @ row)  # posterior latent variance at x, >= 0 exactly
        d2 = self._sn2 + self.jitter_ + max(latent, 0.0)

        # Stage the point in the spare buffer row n: invisible until _n is bumped.
        self._store_input(n, x)
        self._Y[n] = y
        if d2 <= _PIVOT_RTOL * (self._sk2 + self._sn2 + self.jitter_):
            # Numerically a duplicate that the current jitter cannot regularise:
            # refactorise everything with escalated jitter (raises, unchanged, on failure).
            L, jitter = self._factorize(n + 1, self.jitter_, escalate_first=True)
            self._L[: n + 1, : n + 1] = L
            self.jitter_ = jitter
            self._n = n + 1
            self._refresh_views()
            self._beta[: n + 1] = self._solve_columns(self._Y[: n + 1], trans=1)
            self._alpha[: n + 1] = self._solve_columns(self._beta[: n + 1], trans=0)
            return self

        # Bordering identity for the new inverse: with w = (K + s I)^{-1} k = L^{-T} l,
        # alpha_new = [alpha - w a, a] where a = (y - k.alpha) / d^2 = beta_n / d.
        # One extra triangular solve for every output together (O(n^2 + n m)).
        w, info = _dtrtrs(self._Lt, row, lower=0, trans=0)
        if info:
            raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
        dd = math.sqrt(d2)
        beta_n = (y - row @ self._beta[:n]) / dd  # forward-substitution step of L^{-1} Y
        a_n = beta_n / dd
        self._alpha[:n] -= w[:, None] * a_n
        self._alpha[n] = a_n
        self._beta[n] = beta_n
        self._L[n, :n] = row
        self._L[n, n] = dd
        self._n = n + 1
        self._refresh_views()
        return self

    # ---------------------------------------------------------------- predict
    def predict(
        self, X: ArrayLike, return_var: bool = False, include_noise: bool = False
    ) -> FloatArray | tuple[FloatArray, FloatArray]:
        """Posterior mean (and variance) at query points.

        Parameters
        ----------
        X : array_like of shape (N, d), or (d,) for a single point
            A 1-D input is always one point (for ``d = 1`` pass ``N`` points as (N, 1)).
        return_var : bool, default False
            Also return the predictive variance.
        include_noise : bool, default False
            By default the variance is that of the latent function,
            ``sigma_k^2 - k*^T (K + sigma_n^2 I)^{-1} k*`` clipped at 0, i.e. it
            excludes observation noise; with ``include_noise=True`` ``sigma_n^2`` is
            added (variance of a new noisy observation).

        Returns
        -------
        mean : ndarray
            ``(N, m)``; ``(N,)`` if fitted with 1-D ``Y``. For a single ``(d,)``
            point: ``(m,)``, or a scalar if fitted with 1-D ``Y``.
        var : ndarray or float, only if ``return_var``
            ``(N,)``, or a float for a single point. Shared by all outputs.

        Raises
        ------
        NotFittedError
            If the model is not fitted.
        ValueError
            If the number of features differs from the training ``d`` or the
            input is not finite.

        Notes
        -----
        The single-point path costs ``O(n d + n m)`` for the mean (plus one
        ``O(n^2)`` triangular solve for the variance) and avoids per-call overhead.
        Batches are fully vectorised, in row blocks of about 256k kernel entries
        (2 MiB, cache resident), each with one GEMM for the kernel and one TRSM for
        the variance: measured about 2x faster for the mean than one monolithic
        ``(N, n)`` operation, and as fast for the variance.
        """
        self._check_fitted()
        X = np.asarray(X, dtype=np.float64)
        d = self._d
        if X.ndim == 1:
            # Single-point fast path: cached views, no scipy validation.
            if X.shape[0] != d:
                raise ValueError(
                    f"X has {X.shape[0]} features, but the GaussianProcess was fitted with d={d} features"
                )
            k = self._kernel_vector(self._augment(X - self._offset))
            mean = k @ self._alpha_v
            if self._y_1d:
                mean = mean[0]
            if not return_var:
                return mean
            v, info = _dtrtrs(self._Lt, k, 0, 1)  # L^{-1} k; positional args: less call overhead
            if info:
                raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
            var = max(self._sk2 - float(v @ v), 0.0)
            if include_noise:
                var += self._sn2
            return mean, var
        if X.ndim != 2:
            raise ValueError(f"X must have shape (N, {d}) or ({d},), got shape {X.shape}")
        if X.shape[1] != d:
            raise ValueError(
                f"X has {X.shape[1]} features, but the GaussianProcess was fitted with d={d} features"
            )
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinity")
        N, n = X.shape[0], self._n
        mean = np.empty((N, self._m))
        var = np.empty(N) if return_var else None
        block = max(_MIN_BLOCK_ROWS, _BLOCK_ENTRIES // n)
        for s in range(0, N, block):
            Ks = self._kernel_rows(X[s : s + block] - self._offset)
            np.matmul(Ks, self._alpha_v, out=mean[s : s + block])
            if var is not None:
                # V = L^{-1} K*^T in one TRSM; K*^T is a Fortran view, solved in place.
                V, info = _dtrtrs(self._Lt, Ks.T, lower=0, trans=1, overwrite_b=1)
                if info:
                    raise np.linalg.LinAlgError("triangular solve with the Cholesky factor failed")
                var[s : s + block] = self._sk2 - np.einsum("ij,ij->j", V, V)
        if self._y_1d:
            mean = mean[:, 0]
        if var is None:
            return mean
        np.maximum(var, 0.0, out=var)
        if include_noise:
            var += self._sn2
        return mean, var

    # ---------------------------------------------------- marginal likelihood
    @staticmethod
    def _lml(
        theta: FloatArray, D: FloatArray, Y: FloatArray, jitter: float, eval_gradient: bool
    ) -> tuple[float, FloatArray]:
        """LML summed over outputs (R&W eq. 2.30) and its gradient w.r.t. log-params.

        ``D`` is the matrix of squared training distances. Returns ``-inf`` (and a
        zero gradient) if the covariance is not numerically positive definite.
        """
        sk2, ell, sn2 = np.exp(theta)
        n, m = Y.shape
        E = D * (-0.5 / ell)
        np.exp(E, out=E)
        Kse = E
        Kse *= sk2
        K = Kse.copy()
        K.flat[:: n + 1] += sn2 + jitter
        c, info = _dpotrf(K.T, lower=0, clean=1, overwrite_a=1)  # c = L^T (Fortran)
        if info != 0:
            return -np.inf, np.zeros(3)
        alpha, info = lapack.dpotrs(c, Y, lower=0)
        if info != 0:
            return -np.inf, np.zeros(3)
        lml = (
            -0.5 * float(np.einsum("ij,ij->", Y, alpha))
            - m * float(np.sum(np.log(np.diagonal(c))))
            - 0.5 * n * m * _LOG_2PI
        )
        if not eval_gradient:
            return lml, np.zeros(3)
        # d LML / d theta_j = 0.5 tr((alpha alpha^T - m K^{-1}) dK/dtheta_j), summed over outputs.
        # dpotri writes the upper triangle of K^{-1}; the lower one stays zero (clean=1).
        U, info = _dpotri(c, lower=0, overwrite_c=1)
        if info != 0:
            return -np.inf, np.zeros(3)
        P = Kse * D  # dK/dlog(l) = Kse * D / (2 l)

        def tr_inv(S: FloatArray) -> float:
            # tr(K^{-1} S) for symmetric S from the upper triangle only (no symmetrising).
            return 2.0 * float(np.einsum("ij,ij->", U, S)) - float(np.diagonal(U) @ np.diagonal(S))

        # alpha^T S alpha summed over outputs, i.e. tr(alpha alpha^T S).
        g_sk2 = 0.5 * (float(np.einsum("ij,ij->", alpha, Kse @ alpha)) - m * tr_inv(Kse))
        g_ell = (0.25 / ell) * (float(np.einsum("ij,ij->", alpha, P @ alpha)) - m * tr_inv(P))
        g_sn2 = 0.5 * sn2 * (float(np.einsum("ij,ij->", alpha, alpha)) - m * float(np.trace(U)))
        return lml, np.array([g_sk2, g_ell, g_sn2])

    def _theta(self) -> FloatArray:
        return np.log([self._sk2, self._ell, self._sn2])

    def log_marginal_likelihood(
        self, theta: ArrayLike | None = None, eval_gradient: bool = False
    ) -> float | tuple[float, FloatArray]:
        """Log marginal likelihood of the training data, summed over outputs.

        Parameters
        ----------
        theta : array_like of shape (3,), optional
            ``log([sigma_k^2, l, sigma_n^2])``. If ``None``, the fitted model's
            hyper-parameters and ``jitter_`` are used; otherwise the configured
            ``jitter`` (no escalation: a failed factorisation gives ``-inf``).
        eval_gradient : bool, default False
            Also return the analytic gradient w.r.t. ``theta``.

        Returns
        -------
        lml : float
        grad : ndarray of shape (3,), only if ``eval_gradient``

        Notes
        -----
        Equals scikit-learn's ``log_marginal_likelihood`` for ``ConstantKernel(sigma_k^2)
        * RBF(sqrt(l)) + WhiteKernel(sigma_n^2)`` with ``alpha=jitter``; sklearn's
        gradient w.r.t. ``log(length_scale)`` is twice ours w.r.t. ``log(l)``.
        """
        self._check_fitted()
        n = self._n
        Y = self._Y[:n]
        if theta is None and not eval_gradient:
            # Cached factor: O(n m) only.
            lml = (
                -0.5 * float(np.einsum("ij,ij->", Y, self._alpha[:n]))
                - self._m * float(np.sum(np.log(np.diagonal(self._L[:n, :n]))))
                - 0.5 * n * self._m * _LOG_2PI
            )
            return lml
        if theta is None:
            th, jitter = self._theta(), self.jitter_
        else:
            th = np.asarray(theta, dtype=np.float64).reshape(-1)
            if th.shape != (3,) or not np.isfinite(th).all():
                raise ValueError(
                    "theta must be 3 finite values log([signal_variance, length_scale, "
                    f"noise_variance]), got {theta!r}"
                )
            jitter = self.jitter
        D = _sq_dists(self._X[:n], self._X[:n])
        lml, grad = self._lml(th, D, Y, jitter, eval_gradient)
        return (lml, grad) if eval_gradient else lml

    def optimize_hyperparameters(
        self,
        X: ArrayLike,
        Y: ArrayLike,
        n_restarts: int = 3,
        bounds: Any = None,
        random_state: Any = None,
    ) -> GaussianProcess:
        """Maximise the log marginal likelihood, then fit.

        L-BFGS-B in log-space with the analytic gradient, started from the current
        hyper-parameters (clipped into the bounds) and from ``n_restarts`` points
        drawn log-uniformly within the bounds; the best optimum found is kept.

        Parameters
        ----------
        X : array_like of shape (n, d)
        Y : array_like of shape (n, m) or (n,)
        n_restarts : int, default 3
            Number of additional random starts.
        bounds : sequence of 3 (low, high) pairs, optional
            Bounds for ``(signal_variance, length_scale, noise_variance)`` (not
            logged). Default ``((1e-4, 1e8), (1e-4, 1e8), (1e-6, 1e6))``: wide
            enough for data in metres as well as millimetres and mm/s.
        random_state : None, int, numpy.random.Generator or SeedSequence
            Seeds ``numpy.random.default_rng`` for the restarts; results are
            deterministic for a fixed seed.

        Returns
        -------
        self
        """
        self._validate_hyperparameters()
        X, Y2, _ = self._validate_xy(X, Y)
        if int(n_restarts) != n_restarts or n_restarts < 0:
            raise ValueError(f"n_restarts must be a non-negative integer, got {n_restarts!r}")
        b = np.asarray(_DEFAULT_BOUNDS if bounds is None else bounds, dtype=np.float64)
        if b.shape != (3, 2) or not np.isfinite(b).all() or (b <= 0).any():
            raise ValueError("bounds must be 3 (low, high) pairs of finite positive numbers")
        if (b[:, 0] > b[:, 1]).any():
            raise ValueError("bounds must satisfy low <= high")
        log_b = np.log(b)
        rng = np.random.default_rng(random_state)
        theta0 = np.log([self.signal_variance, self.length_scale, self.noise_variance])
        starts = [np.clip(theta0, log_b[:, 0], log_b[:, 1])]
        starts += [rng.uniform(log_b[:, 0], log_b[:, 1]) for _ in range(int(n_restarts))]
        D = _sq_dists(X, X)  # hyper-parameter independent: computed once
        jitter = self.jitter

        def objective(th: FloatArray) -> tuple[float, FloatArray]:
            lml, grad = self._lml(th, D, Y2, jitter, True)
            if not np.isfinite(lml):
                return np.inf, np.zeros(3)
            return -lml, -grad

        best_theta, best_f = starts[0], np.inf
        for th0 in starts:
            res = minimize(objective, th0, jac=True, method="L-BFGS-B", bounds=log_b)
            if res.fun < best_f:
                best_theta, best_f = res.x, float(res.fun)
        if not np.isfinite(best_f):
            raise np.linalg.LinAlgError("log marginal likelihood could not be evaluated at any start point")
        sk2, ell, sn2 = np.exp(best_theta)
        self.set_params(signal_variance=sk2, length_scale=ell, noise_variance=sn2)
        return self.fit(X, Y)
