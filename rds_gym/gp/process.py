"""A thin multi-output Gaussian process: fit / add / predict / ML-II, scikit-learn style.

``m`` independent GPs, one per output dimension, share the paper's kernel
(:class:`~rds_gym.gp.kernel.SquaredExponential`), so one Cholesky factor ``L`` of
``K_SE(X, X) + (sigma_n^2 + jitter) I`` (:class:`~rds_gym.gp.cholesky.GrowingCholesky`) serves every
output, and the weights ``alpha = (K + sigma_n^2 I)^{-1} Y`` are an ``(n, m)`` matrix.

Not-fitted models raise :class:`NotFittedError`, a subclass of both ``ValueError`` and
``AttributeError`` (as in scikit-learn), so ``hasattr(gp, "L_")`` is ``False`` before fitting.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike

from rds_gym import persistence, validation
from rds_gym.gp.cholesky import GrowingCholesky
from rds_gym.gp.data import FloatArray, readonly, validate_xy
from rds_gym.gp.hyperparameters import (
    MAX_OPTIMIZE_POINTS,
    WARN_OPTIMIZE_POINTS,
    HyperparameterBoundWarning,
    SlowOptimizationWarning,
    maximum_likelihood_kernel,
)
from rds_gym.gp.kernel import HYPERPARAMETER_NAMES, SquaredExponential, reject_renamed, sq_dists
from rds_gym.gp.likelihood import (
    OptimizationProgress,
    log_marginal_likelihood,
    log_marginal_likelihood_from_factor,
)

__all__ = [
    "GaussianProcess",
    "HyperparameterBoundWarning",
    "MAX_OPTIMIZE_POINTS",
    "NotFittedError",
    "SlowOptimizationWarning",
    "WARN_OPTIMIZE_POINTS",
]


# Batch prediction works on row blocks of about this many kernel entries (2 MiB): cache-resident
# blocks make the elementwise passes and the TRSM markedly faster.
_BLOCK_ENTRIES = 1 << 18
_MIN_BLOCK_ROWS = 64
_PARAM_NAMES = (*HYPERPARAMETER_NAMES, "jitter")


class NotFittedError(ValueError, AttributeError):
    """Raised when a :class:`GaussianProcess` is used before :meth:`~GaussianProcess.fit`."""


class GaussianProcess:
    """Multi-output GP regressor with the paper's squared-exponential kernel (Eq. ``se_rbf``).

    All outputs are independent GPs sharing
    ``k(x_i, x_j) = sigma_k^2 exp(-|x_i - x_j|^2 / (2 l)) + sigma_n^2 delta_ij``, so one Cholesky
    factor serves every output. ``squared_length_scale`` is the paper's ``l``, a **squared** length
    (units of ``x^2``): the scikit-learn equivalent is ``RBF(length_scale=sqrt(l))``, and
    ``kernel_.length`` gives ``sqrt(l)`` of a fitted model. See :mod:`rds_gym.gp.cholesky` for the
    jitter policy and the incremental update.

    Following scikit-learn, ``__init__`` only stores the parameters; they are validated (through
    :mod:`rds_gym.validation`) when the model is fitted.

    Parameters
    ----------
    signal_variance : float, default 1.0
        ``sigma_k^2`` (finite, > 0).
    squared_length_scale : float, default 1.0
        The paper's ``l`` (finite, > 0), units of ``x^2``. (Renamed from ``length_scale``, which now
        raises ``TypeError``.)
    noise_variance : float, default 0.1
        ``sigma_n^2`` (finite, > 0), observation-noise variance.
    jitter : float, default 1e-10
        Extra constant (finite, >= 0) added to the diagonal for numerical stability; escalated
        automatically if the factorisation fails.

    Attributes
    ----------
    kernel_ : SquaredExponential
        The kernel (hyper-parameters, and bounds if optimised) the model was fitted with.
    X_train_ : ndarray of shape (n, d)
        Training inputs (read-only view).
    Y_train_ : ndarray of shape (n, m) or (n,)
        Training targets, with the shape they were given in (read-only view).
    L_ : ndarray of shape (n, n)
        Lower Cholesky factor of ``K_SE(X, X) + (sigma_n^2 + jitter_) I`` (read-only view).
    alpha_ : ndarray of shape (n, m) or (n,)
        ``(K + (sigma_n^2 + jitter_) I)^{-1} Y`` (same shape convention as ``Y_train_``).
    n_train_ : int
        Number of training points.
    jitter_ : float
        Jitter actually used by the current factorisation.

    Notes
    -----
    The hyper-parameters are copied at :meth:`fit` time: changing them afterwards (e.g. with
    :meth:`set_params`) has no effect until the next ``fit``. Buffers grow by capacity doubling in
    :meth:`add`, so after adding to a model fitted on ``n`` points the factor may occupy up to
    ``(2n)^2`` doubles. Instances are not safe to mutate concurrently from several threads.
    """

    def __init__(
        self,
        signal_variance: float = 1.0,
        squared_length_scale: float = 1.0,
        noise_variance: float = 0.1,
        jitter: float = 1e-10,
        **renamed: Any,
    ) -> None:
        reject_renamed("GaussianProcess", renamed)
        self.signal_variance = signal_variance
        self.squared_length_scale = squared_length_scale
        self.noise_variance = noise_variance
        self.jitter = jitter
        self._n = 0
        self._fitted = False

    # ------------------------------------------------------------------ params
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor parameters: ``signal_variance``, ``squared_length_scale``,
        ``noise_variance`` and ``jitter`` (scikit-learn style; ``GaussianProcess(**p)`` clones)."""
        return {name: getattr(self, name) for name in _PARAM_NAMES}

    def set_params(self, **params: Any) -> GaussianProcess:
        """Set constructor parameters; they are validated and take effect at the next :meth:`fit`."""
        unknown = {k: v for k, v in params.items() if k not in _PARAM_NAMES}
        if "length_scale" in unknown:
            reject_renamed("GaussianProcess.set_params", {"length_scale": unknown["length_scale"]})
        if unknown:
            raise ValueError(
                f"invalid parameter(s) {sorted(unknown)} for GaussianProcess; valid: {_PARAM_NAMES}"
            )
        for key, value in params.items():
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def _make_kernel(self, bounds: Any = None) -> SquaredExponential:
        # Validates the hyper-parameters (TypeError for strings, ValueError for NaN / <= 0).
        return SquaredExponential(
            self.signal_variance, self.squared_length_scale, self.noise_variance, bounds
        )

    # -------------------------------------------------------- fitted attributes
    def _check_fitted(self) -> None:
        if not self._fitted:
            raise NotFittedError("This GaussianProcess is not fitted yet; call fit(X, Y) or add(x, y) first.")

    @property
    def kernel_(self) -> SquaredExponential:
        self._check_fitted()
        return self._kern

    @property
    def X_train_(self) -> FloatArray:
        self._check_fitted()
        return readonly(self._X[: self._n])

    @property
    def Y_train_(self) -> FloatArray:
        self._check_fitted()
        Y = self._Y[: self._n]
        return readonly(Y[:, 0] if self._y_1d else Y)

    @property
    def L_(self) -> FloatArray:
        self._check_fitted()
        return self._chol.L

    @property
    def alpha_(self) -> FloatArray:
        self._check_fitted()
        a = self._alpha[: self._n]
        return readonly(a[:, 0] if self._y_1d else a)

    @property
    def n_train_(self) -> int:
        self._check_fitted()
        return self._n

    @property
    def jitter_(self) -> float:
        self._check_fitted()
        return self._chol.jitter

    # ---------------------------------------------------------------- buffers
    def _latent_gram(self, n: int) -> FloatArray:
        """Fresh C-ordered ``K_SE`` of the first ``n`` training points (for the factorisation)."""
        Xc = self._Xc[:n]
        h = self._A[:n, self._d]
        # Exponent log(sk2) - |xi - xj|^2 / (2 l) = xi.xj / l + h_i + h_j (centred x).
        K = Xc @ Xc.T
        K *= 1.0 / self._kern.squared_length_scale
        K += h[:, None]
        K += h[None, :]
        return self._kern.exp_exponent(K)

    def _refresh_views(self) -> None:
        # Cached n-dependent views used by the hot paths (predict, add).
        n = self._n
        self._Lt = self._chol.upper
        self._A_v = self._A[:n]
        self._alpha_v = self._alpha[:n]

    def _allocate(self, cap: int) -> None:
        d, m = self._d, self._m
        self._cap = cap
        self._X = np.zeros((cap, d))  # inputs as given
        self._Xc = np.zeros((cap, d))  # centred: X - offset
        # Augmented rows [(x - offset) / l, h(x), 1] (see SquaredExponential.training_rows): the
        # kernel exponent against every training x is one product A @ [q - offset, 1, h(q)].
        self._A = np.zeros((cap, d + 2))
        self._A[:, d + 1] = 1.0
        self._Y = np.zeros((cap, m))
        self._beta = np.zeros((cap, m))  # L^{-1} Y
        self._alpha = np.zeros((cap, m))  # L^{-T} L^{-1} Y

    def _grow(self) -> None:
        """Double the buffer capacity (amortised O(n) copy per added point)."""
        n = self._n
        old = (self._X, self._Xc, self._A, self._Y, self._beta, self._alpha)
        self._allocate(max(2 * self._cap, 4))
        new = (self._X, self._Xc, self._A, self._Y, self._beta, self._alpha)
        for a_new, a_old in zip(new, old, strict=True):
            a_new[:n] = a_old[:n]
        self._chol.reserve(self._cap)
        self._refresh_views()

    def _solve_weights(self, n: int) -> None:
        """``beta = L^{-1} Y`` and ``alpha = L^{-T} beta`` for the first ``n`` points from scratch."""
        self._beta[:n] = self._chol.solve_columns(self._Y[:n], lower=True)
        self._alpha[:n] = self._chol.solve_columns(self._beta[:n], lower=False)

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
        TypeError
            For non-numeric hyper-parameters or data.
        ValueError
            On malformed or non-finite input, non-positive hyper-parameters, or coordinates so
            large that squared distances overflow.
        numpy.linalg.LinAlgError
            If the factorisation fails even with the maximal jitter (see :mod:`rds_gym.gp.cholesky`);
            the model is then left unfitted.
        """
        return self._fit(self._make_kernel(), X, Y)

    def _fit(self, kernel: SquaredExponential, X: ArrayLike, Y: ArrayLike) -> GaussianProcess:
        jitter = validation.non_negative("jitter", self.jitter)
        X2, Y2, y_1d = validate_xy(X, Y)
        n, d = X2.shape
        # While a model file is loaded, its GPs may factorise only so many points (n^2 memory, n^3
        # time): refused here, before anything is allocated; a no-op otherwise.
        persistence.charge_train_points(n, f"a Gaussian process of {n} points in {d} dimensions")
        self._fitted = False  # stays False if anything below raises
        self._kern = kernel
        self._d, self._m, self._y_1d = d, Y2.shape[1], y_1d
        self._allocate(n)
        self._X[:] = X2
        # Fixed shift for the norm expansion of squared distances (reduces cancellation).
        self._offset = X2.mean(axis=0)
        np.subtract(X2, self._offset, out=self._Xc)
        kernel.training_rows(self._Xc, self._A)  # raises if the coordinates overflow
        self._Y[:] = Y2
        self._n = n
        self._chol = GrowingCholesky(kernel.signal_variance, kernel.noise_variance)
        self._chol.factorize(self._latent_gram, n, jitter)
        self._refresh_views()
        self._solve_weights(n)
        self._fitted = True
        return self

    # -------------------------------------------------------------------- add
    def add(self, x: ArrayLike, y: ArrayLike) -> GaussianProcess:
        """Add one training point, extending the Cholesky factor in ``O(n^2)``.

        The new factor row is ``l = L^{-1} k(X, x)`` (:meth:`GrowingCholesky.append`). ``alpha_`` is
        then updated with the bordering identity of the new inverse: with
        ``w = L^{-T} l = (K + sigma_n^2 I)^{-1} k`` (one back substitution shared by all outputs) and
        ``a = (y - k.alpha) / d^2``, ``alpha_new = [alpha - w a^T; a^T]``, i.e. ``O(n^2 + n m)`` in
        total. (Measured over 1500 successive adds, the deviation from a batch ``fit`` is the same
        as when ``alpha`` is recomputed by ``m`` full back substitutions, at a third of the cost for
        ``m = 2``.)

        Parameters
        ----------
        x : array_like of shape (d,) or (1, d)
        y : array_like of shape (m,) or (1, m), or a scalar when ``m == 1``
            On an unfitted model, ``add`` is ``fit`` on one point: a scalar ``y`` then means 1-D
            targets, a ``(m,)`` vector means ``m`` outputs.

        Returns
        -------
        self

        Raises
        ------
        numpy.linalg.LinAlgError
            If a numerically duplicate point cannot be regularised; the model is then unchanged.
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

        persistence.charge_train_points(1)
        n = self._n
        kern = self._kern
        qa = kern.query_row(x - self._offset)  # raises if x is too large for the kernel
        k = kern.exp_exponent(self._A_v @ qa)
        if n == self._cap:
            self._grow()
        # Stage the point in the spare buffer row n: invisible until _n is bumped.
        xc = qa[:d]
        self._X[n] = x
        self._Xc[n] = xc
        self._A[n, :d] = xc * (1.0 / kern.squared_length_scale)
        self._A[n, d] = qa[d + 1]
        self._Y[n] = y
        appended = self._chol.append(k, self._latent_gram)  # raises, unchanged, on failure
        self._n = n + 1
        self._refresh_views()
        if appended is None:  # refactorised with escalated jitter
            self._solve_weights(n + 1)
            return self
        # Bordering identity: alpha_new = [alpha - w a, a] with w = L^{-T} l (old factor) and
        # a = (y - k.alpha) / d^2 = beta_n / d; one extra triangular solve for all outputs.
        row, dd = appended
        w = self._chol.solve_upper(row, n)
        beta_n = (y - row @ self._beta[:n]) / dd  # forward-substitution step of L^{-1} Y
        a_n = beta_n / dd
        self._alpha[:n] -= w[:, None] * a_n
        self._alpha[n] = a_n
        self._beta[n] = beta_n
        return self

    # ---------------------------------------------------------------- predict
    @overload
    def predict(
        self, X: ArrayLike, return_var: Literal[False] = False, include_noise: bool = False
    ) -> FloatArray: ...
    @overload
    def predict(
        self, X: ArrayLike, return_var: Literal[True], include_noise: bool = False
    ) -> tuple[FloatArray, FloatArray | float]: ...
    @overload
    def predict(
        self, X: ArrayLike, return_var: bool, include_noise: bool = False
    ) -> FloatArray | tuple[FloatArray, FloatArray | float]: ...

    def predict(
        self, X: ArrayLike, return_var: bool = False, include_noise: bool = False
    ) -> FloatArray | tuple[FloatArray, FloatArray | float]:
        """Posterior mean (and variance) at query points.

        Parameters
        ----------
        X : array_like of shape (N, d), or (d,) for a single point
            A 1-D input is always one point (for ``d = 1`` pass ``N`` points as (N, 1)).
        return_var : bool, default False
            Also return the predictive variance.
        include_noise : bool, default False
            By default the variance is that of the latent function,
            ``sigma_k^2 - k*^T (K + sigma_n^2 I)^{-1} k*`` clipped at 0, i.e. it excludes observation
            noise; with ``include_noise=True`` ``sigma_n^2`` is added (a new noisy observation).

        Returns
        -------
        mean : ndarray
            ``(N, m)``; ``(N,)`` if fitted with 1-D ``Y``. For a single ``(d,)`` point: ``(m,)``, or a
            scalar if fitted with 1-D ``Y``.
        var : ndarray or float, only if ``return_var``
            ``(N,)``, or a float for a single ``(d,)`` point. Shared by all outputs.

        Raises
        ------
        NotFittedError
            If the model is not fitted.
        ValueError
            If the number of features differs from the training ``d``, the input is not finite, or
            it is so large that squared distances overflow.

        Notes
        -----
        A single point, ``(d,)`` or ``(1, d)``, takes a fast path: ``O(n d + n m)`` for the mean (plus
        one ``O(n^2)`` triangular solve for the variance) without per-call overhead. Batches are
        vectorised in row blocks of about 256k kernel entries (2 MiB, cache resident), each with one
        GEMM for the kernel and one TRSM for the variance: measured about 2x faster for the mean
        than one monolithic ``(N, n)`` operation, and as fast for the variance.
        """
        self._check_fitted()
        X = np.asarray(X, dtype=np.float64)
        d = self._d
        if X.ndim == 1 or (X.ndim == 2 and X.shape[0] == 1):
            # Single-point fast path: cached views, no scipy validation.
            if X.shape[-1] != d:
                raise ValueError(
                    f"X has {X.shape[-1]} features, but the GaussianProcess was fitted with d={d} features"
                )
            row = X.ndim == 2
            kern = self._kern
            k = kern.exp_exponent(self._A_v @ kern.query_row((X[0] if row else X) - self._offset))
            mean = k @ self._alpha_v
            if self._y_1d:
                mean = mean if row else mean[0]
            elif row:
                mean = mean[None, :]
            if not return_var:
                return mean
            v = self._chol.solve_lower(k)
            var1 = max(kern.signal_variance - float(v @ v), 0.0)
            if include_noise:
                var1 += kern.noise_variance
            return (mean, np.array([var1])) if row else (mean, var1)
        if X.ndim != 2:
            raise ValueError(f"X must have shape (N, {d}) or ({d},), got shape {X.shape}")
        if X.shape[1] != d:
            raise ValueError(
                f"X has {X.shape[1]} features, but the GaussianProcess was fitted with d={d} features"
            )
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinity")
        kern = self._kern
        N, n = X.shape[0], self._n
        mean = np.empty((N, self._m))
        var = np.empty(N) if return_var else None
        block = max(_MIN_BLOCK_ROWS, _BLOCK_ENTRIES // n)
        for s in range(0, N, block):
            Ks = kern.exp_exponent(kern.query_rows(X[s : s + block] - self._offset) @ self._A_v.T)
            np.matmul(Ks, self._alpha_v, out=mean[s : s + block])
            if var is not None:
                # V = L^{-1} K*^T in one TRSM; K*^T is a Fortran view, solved in place.
                V = self._chol.solve_lower_inplace(Ks.T)
                var[s : s + block] = kern.signal_variance - np.einsum("ij,ij->j", V, V)
        if self._y_1d:
            mean = mean[:, 0]
        if var is None:
            return mean
        np.maximum(var, 0.0, out=var)
        if include_noise:
            var += kern.noise_variance
        return mean, var

    # ---------------------------------------------------- marginal likelihood
    @overload
    def log_marginal_likelihood(
        self, theta: ArrayLike | None = None, eval_gradient: Literal[False] = False
    ) -> float: ...
    @overload
    def log_marginal_likelihood(
        self, theta: ArrayLike | None, eval_gradient: Literal[True]
    ) -> tuple[float, FloatArray]: ...
    @overload
    def log_marginal_likelihood(
        self, theta: ArrayLike | None = None, *, eval_gradient: Literal[True]
    ) -> tuple[float, FloatArray]: ...

    def log_marginal_likelihood(
        self, theta: ArrayLike | None = None, eval_gradient: bool = False
    ) -> float | tuple[float, FloatArray]:
        """Log marginal likelihood of the training data, summed over outputs.

        Parameters
        ----------
        theta : array_like of shape (3,), optional
            ``log([signal_variance, squared_length_scale, noise_variance])``. If ``None``, the
            fitted model's hyper-parameters and ``jitter_`` are used; otherwise the configured
            ``jitter`` (no escalation: a failed factorisation gives ``-inf``).
        eval_gradient : bool, default False
            Also return the analytic gradient w.r.t. ``theta``.

        Returns
        -------
        lml : float
        grad : ndarray of shape (3,), only if ``eval_gradient``

        Notes
        -----
        Equals scikit-learn's ``log_marginal_likelihood`` for ``ConstantKernel(sigma_k^2) *
        RBF(sqrt(l)) + WhiteKernel(sigma_n^2)`` with ``alpha=jitter``; scikit-learn's gradient
        w.r.t. ``log(length_scale)`` is twice ours w.r.t. ``log(l)``. See
        :mod:`rds_gym.gp.likelihood`.
        """
        self._check_fitted()
        n = self._n
        Y = self._Y[:n]
        if theta is None and not eval_gradient:
            return log_marginal_likelihood_from_factor(self._chol.L, Y, self._alpha[:n])  # O(n m)
        if theta is None:
            th, jitter = self._kern.theta, self._chol.jitter
        else:
            th = np.asarray(validation.finite_array("theta", theta), dtype=np.float64).reshape(-1)
            if th.shape != (3,):
                raise ValueError(
                    f"theta must be 3 finite values log([{', '.join(HYPERPARAMETER_NAMES)}]), got {theta!r}"
                )
            jitter = validation.non_negative("jitter", self.jitter)
        D = sq_dists(self._X[:n], self._X[:n])
        lml, grad = log_marginal_likelihood(th, D, Y, jitter, eval_gradient)
        return (lml, grad) if eval_gradient else lml

    def optimize_hyperparameters(
        self,
        X: ArrayLike,
        Y: ArrayLike,
        n_restarts: int = 3,
        bounds: Any = None,
        random_state: Any = None,
        *,
        max_optimize_points: int = MAX_OPTIMIZE_POINTS,
        warn_optimize_points: int = WARN_OPTIMIZE_POINTS,
        callback: Callable[[OptimizationProgress], None] | None = None,
    ) -> GaussianProcess:
        """Maximise the log marginal likelihood (ML-II), set the hyper-parameters, then fit.

        L-BFGS-B in log space with the analytic gradient from the current hyper-parameters and
        ``n_restarts`` random starts within ``bounds``; limits on the number of points, warnings and
        errors: :func:`rds_gym.gp.hyperparameters.maximum_likelihood_kernel`, which documents every
        parameter. Returns ``self``.
        """
        kernel, X2, Y2, y_1d = maximum_likelihood_kernel(
            self._make_kernel(),
            self.jitter,
            X,
            Y,
            n_restarts,
            bounds,
            random_state,
            max_optimize_points=max_optimize_points,
            warn_optimize_points=warn_optimize_points,
            callback=callback,
        )
        self.set_params(**kernel.hyperparameters())
        return self._fit(kernel, X2, Y2[:, 0] if y_1d else Y2)
