"""The paper's squared-exponential kernel (Saveriano & Lee 2018, Eq. ``se_rbf``) and its hyper-parameters.

::

    k(x_i, x_j) = sigma_k^2 exp(-|x_i - x_j|^2 / (2 l)) + sigma_n^2 delta_ij

* ``signal_variance`` is the paper's ``sigma_k^2``.
* ``squared_length_scale`` is the paper's ``l``. It divides the *squared* distance, so it is a
  squared length (units of ``x^2``); :attr:`SquaredExponential.length` ``= sqrt(l)`` is a length and
  equals scikit-learn's ``RBF(length_scale=...)``. The equivalent scikit-learn kernel is
  ``ConstantKernel(sigma_k^2) * RBF(length_scale=sqrt(l)) + WhiteKernel(sigma_n^2)``.
* ``noise_variance`` is the paper's ``sigma_n^2``. The ``delta`` term is read as observation noise
  (a Kronecker delta over *training samples*, like scikit-learn's ``WhiteKernel``): the training
  covariance is ``K_SE(X, X) + sigma_n^2 I`` while cross-covariances ``k(x*, X)`` have the SE part
  only. (Read literally as equality of coordinates, duplicated demonstration points would be
  perfectly correlated and the covariance singular.)

Hyper-parameters are optimised in log space, ``theta = log([sigma_k^2, l, sigma_n^2])``, always in
this order (:data:`HYPERPARAMETER_NAMES`); bounds are given in the same order, not logged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rds_gym import validation

__all__ = [
    "DEFAULT_BOUNDS",
    "HYPERPARAMETER_NAMES",
    "SquaredExponential",
    "check_bounds",
    "check_coordinate_scale",
    "reject_renamed",
    "sq_dists",
    "squared_exponential",
]

FloatArray = NDArray[np.float64]

HYPERPARAMETER_NAMES: tuple[str, str, str] = ("signal_variance", "squared_length_scale", "noise_variance")
# Default L-BFGS-B box for (sigma_k^2, l, sigma_n^2): covers data in metres as well as in millimetres
# and mm/s (sigma_k up to 1e4 mm/s, sqrt(l) up to 1e4 mm).
DEFAULT_BOUNDS: tuple[tuple[float, float], ...] = ((1e-4, 1e8), (1e-4, 1e8), (1e-6, 1e6))
# Kernel exponents are sums of three terms (x.q / l + h(x) + h(q)); keeping each term below
# max_float / 8 in magnitude means no sum can overflow to inf - inf = NaN.
_SAFE = float(np.finfo(np.float64).max) / 8.0

_RENAMED = {
    "length_scale": (
        "squared_length_scale",
        "length_scale was renamed squared_length_scale (the paper's l, in units of x^2, dividing the "
        "squared distance); pass squared_length_scale=length**2 for a length (scikit-learn's "
        "RBF length_scale), or squared_length_scale=<old length_scale value> to keep old code's meaning",
    )
}


def reject_renamed(owner: str, kwargs: dict[str, Any]) -> None:
    """Raise ``TypeError`` for keyword arguments that were renamed (with what to pass) or unknown."""
    for key in kwargs:
        if key in _RENAMED:
            raise TypeError(f"{owner}: {_RENAMED[key][1]}")
    if kwargs:
        raise TypeError(f"{owner} got unexpected keyword argument(s) {sorted(kwargs)}")


def check_coordinate_scale(
    max_sq_norm: float, squared_length_scale: float, coords: FloatArray, name: str = "X"
) -> None:
    """Refuse coordinates whose squared distances (over ``2 l``) overflow float64.

    ``max_sq_norm`` is the largest squared norm of the centred coordinates ``coords``. Such inputs
    are finite, but the kernel's exponent would be ``inf - inf``: the Gram matrix fills with NaN,
    which used to surface as a misleading "duplicate points" factorisation failure.
    """
    if max_sq_norm * (0.5 / squared_length_scale) <= _SAFE:  # False for NaN too
        return
    largest = float(np.abs(coords).max()) if coords.size else 0.0
    raise ValueError(
        f"{name} coordinates are too large for the squared-exponential kernel: |{name} - mean| reaches "
        f"{largest:.3g}, so squared distances divided by 2 * squared_length_scale "
        f"(= {squared_length_scale:.3g}) overflow float64. The points are not coincident; scale the "
        "data (e.g. to metres, or divide by its standard deviation) and the length scale with it."
    )


def sq_dists(A: FloatArray, B: FloatArray) -> FloatArray:
    """Pairwise squared Euclidean distances, ``(Na, d), (Nb, d) -> (Na, Nb)``.

    Uses ``|a|^2 + |b|^2 - 2 a.b`` (one matrix product). Both sets are first shifted by the mean of
    ``B``: distances are translation invariant, and centring shrinks the norms, hence the
    cancellation error of the expansion. Round-off negatives are clipped to 0.

    Raises
    ------
    ValueError
        If the coordinates are so large that the squared distances overflow.
    """
    shift = B.mean(axis=0) if B.shape[0] else np.zeros(B.shape[1])
    Ac = A - shift
    Bc = B - shift
    na = np.einsum("ij,ij->i", Ac, Ac)
    nb = np.einsum("ij,ij->i", Bc, Bc)
    # With l = 1/2 the check bounds |a|^2 and |b|^2, so |a|^2 + |b|^2 + 2|a.b| stays finite.
    check_coordinate_scale(float(na.max(initial=0.0)), 0.5, Ac)
    check_coordinate_scale(float(nb.max(initial=0.0)), 0.5, Bc)
    D = Ac @ Bc.T
    D *= -2.0
    D += na[:, None]
    D += nb[None, :]
    np.maximum(D, 0.0, out=D)
    return D


def check_bounds(bounds: Any) -> tuple[tuple[float, float], ...]:
    """Validate optimiser bounds: ``None`` (the defaults) or 3 ``(low, high)`` pairs.

    Returns the pairs as floats, in the order of :data:`HYPERPARAMETER_NAMES`. Each pair must hold
    finite numbers with ``0 < low <= high`` (bounds are on the hyper-parameters, not their logs).
    """
    if bounds is None:
        return DEFAULT_BOUNDS
    if isinstance(bounds, (str, bytes)) or not isinstance(bounds, (Sequence, np.ndarray)):
        raise TypeError(
            f"bounds must be None or 3 (low, high) pairs for {HYPERPARAMETER_NAMES}, got {bounds!r}"
        )
    if len(bounds) != 3:
        raise ValueError(
            f"bounds must be 3 (low, high) pairs, one for each of {', '.join(HYPERPARAMETER_NAMES)} "
            f"(in this order); got {len(bounds)} entries: {bounds!r}"
        )
    out = []
    for i, (name, pair) in enumerate(zip(HYPERPARAMETER_NAMES, bounds, strict=True)):
        what = f"bounds[{i}] (for {name})"
        if isinstance(pair, (str, bytes)) or not isinstance(pair, (Sequence, np.ndarray)) or len(pair) != 2:
            raise ValueError(f"{what} must be a (low, high) pair, got {pair!r}")
        try:
            low, high = validation.real(f"{what} low", pair[0]), validation.real(f"{what} high", pair[1])
        except ValueError:
            raise ValueError(
                f"{what} must be finite, got {tuple(pair)!r}; a bound computed from the data "
                "(e.g. (0.3 * extent)**2) overflows for data of extreme scale: scale the data"
            ) from None
        if not 0.0 < low <= high:
            hint = (
                "; a bound computed from the data (e.g. (0.1 * extent)**2) underflows to 0 for data "
                "of extreme scale: scale the data"
                if low == 0.0
                else ""
            )
            raise ValueError(f"{what} must satisfy 0 < low <= high, got ({low!r}, {high!r}){hint}")
        out.append((low, high))
    return tuple(out)


class SquaredExponential:
    """The paper's kernel: ``sigma_k^2 exp(-|d|^2 / (2 l))``, plus ``sigma_n^2`` on the training diagonal.

    An immutable value object holding the three hyper-parameters, the bounds used when they are
    optimised, and the derivatives of the training covariance w.r.t. their logarithms.

    Parameters
    ----------
    signal_variance : float, default 1.0
        ``sigma_k^2`` (finite, > 0).
    squared_length_scale : float, default 1.0
        The paper's ``l`` (finite, > 0), a **squared** length (units of ``x^2``); see :attr:`length`.
    noise_variance : float, default 0.1
        ``sigma_n^2`` (finite, > 0), the observation-noise variance.
    bounds : None or 3 (low, high) pairs, default None
        Optimiser box for ``(signal_variance, squared_length_scale, noise_variance)``;
        ``None`` means :data:`DEFAULT_BOUNDS`. See :func:`check_bounds`.

    Raises
    ------
    TypeError
        For non-numbers (e.g. strings) and for the old keyword ``length_scale`` (renamed).
    ValueError
        For NaN, infinite or non-positive values.
    """

    __slots__ = ("_sk2", "_l", "_sn2", "_bounds", "_log_sk2", "_half_inv_l", "_inv_l")

    def __init__(
        self,
        signal_variance: float = 1.0,
        squared_length_scale: float = 1.0,
        noise_variance: float = 0.1,
        bounds: Any = None,
        **renamed: Any,
    ) -> None:
        reject_renamed("SquaredExponential", renamed)
        self._sk2 = validation.positive("signal_variance", signal_variance)
        self._l = validation.positive("squared_length_scale", squared_length_scale)
        self._sn2 = validation.positive("noise_variance", noise_variance)
        self._bounds = check_bounds(bounds)
        self._log_sk2 = math.log(self._sk2)
        self._half_inv_l = 0.5 / self._l
        self._inv_l = 1.0 / self._l

    # ------------------------------------------------------------------ parameters
    @property
    def signal_variance(self) -> float:
        """``sigma_k^2``."""
        return self._sk2

    @property
    def squared_length_scale(self) -> float:
        """The paper's ``l`` (units of ``x^2``)."""
        return self._l

    @property
    def l(self) -> float:  # noqa: E743 -- the paper's symbol
        """The paper's symbol for :attr:`squared_length_scale`."""
        return self._l

    @property
    def length(self) -> float:
        """``sqrt(l)``, a length (units of ``x``): scikit-learn's ``RBF`` ``length_scale``."""
        return math.sqrt(self._l)

    @property
    def noise_variance(self) -> float:
        """``sigma_n^2``."""
        return self._sn2

    @property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        """Optimiser box, one ``(low, high)`` pair per entry of :data:`HYPERPARAMETER_NAMES`."""
        return self._bounds

    @property
    def log_bounds(self) -> FloatArray:
        """``log(bounds)``, shape ``(3, 2)``: the box in the space of :attr:`theta`."""
        return np.log(np.asarray(self._bounds, dtype=np.float64))

    @property
    def theta(self) -> FloatArray:
        """``log([sigma_k^2, l, sigma_n^2])``, the optimiser's coordinates."""
        return np.log([self._sk2, self._l, self._sn2])

    def hyperparameters(self) -> dict[str, float]:
        """``{"signal_variance", "squared_length_scale", "noise_variance"}`` as a dict."""
        return dict(zip(HYPERPARAMETER_NAMES, (self._sk2, self._l, self._sn2), strict=True))

    @classmethod
    def from_theta(cls, theta: ArrayLike, bounds: Any = None) -> SquaredExponential:
        """The kernel with hyper-parameters ``exp(theta)`` (see :attr:`theta`)."""
        th = np.asarray(theta, dtype=np.float64).reshape(-1)
        if th.shape != (3,):
            raise ValueError(
                f"theta must be 3 values log([{', '.join(HYPERPARAMETER_NAMES)}]), got {theta!r}"
            )
        sk2, ell, sn2 = np.exp(th)
        return cls(float(sk2), float(ell), float(sn2), bounds)

    def with_theta(self, theta: ArrayLike) -> SquaredExponential:
        """A copy with hyper-parameters ``exp(theta)`` and the same bounds."""
        return self.from_theta(theta, self._bounds)

    def __repr__(self) -> str:
        bounds = "" if self._bounds == DEFAULT_BOUNDS else f", bounds={self._bounds!r}"
        return (
            f"SquaredExponential(signal_variance={self._sk2!r}, squared_length_scale={self._l!r}, "
            f"noise_variance={self._sn2!r}{bounds})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SquaredExponential):
            return NotImplemented
        return (self._sk2, self._l, self._sn2, self._bounds) == (
            other._sk2,
            other._l,
            other._sn2,
            other._bounds,
        )

    def __hash__(self) -> int:
        return hash((self._sk2, self._l, self._sn2, self._bounds))

    # -------------------------------------------------------------- evaluation
    def __call__(self, A: ArrayLike, B: ArrayLike | None = None) -> FloatArray:
        """SE cross-covariance ``K_SE(A, B)`` of shape ``(Na, Nb)``, without the noise term.

        ``B`` defaults to ``A``. Inputs are 2-D ``(N, d)`` arrays of finite numbers.
        """
        A2 = validation.finite_array("A", A, ndim=2)
        B2 = A2 if B is None else validation.finite_array("B", B, ndim=2)
        if A2.shape[1] != B2.shape[1]:
            raise ValueError(
                f"A and B must have the same number of features, got {A2.shape[1]} and {B2.shape[1]}"
            )
        return self.se_from_sq_dists(sq_dists(A2, B2), overwrite=True)

    def covariance(self, X: ArrayLike) -> FloatArray:
        """Training covariance ``K_SE(X, X) + sigma_n^2 I`` (paper's kernel with the delta term)."""
        K = self(X)
        K.flat[:: K.shape[0] + 1] += self._sn2
        return K

    def se_from_sq_dists(self, D: FloatArray, overwrite: bool = False) -> FloatArray:
        """``sigma_k^2 exp(-D / (2 l))`` for squared distances ``D`` (computed in ``D`` if ``overwrite``)."""
        K = D if overwrite else D * (-0.5 / self._l)
        if overwrite:
            K *= -0.5 / self._l
        np.exp(K, out=K)
        K *= self._sk2
        return K

    def gradient_from_sq_dists(
        self, D: FloatArray, K_se: FloatArray
    ) -> tuple[tuple[float, FloatArray | None], ...]:
        """Derivatives of ``K = K_SE + sigma_n^2 I`` w.r.t. :attr:`theta`, as ``(scale, matrix)`` pairs.

        ``dK/dtheta_j = scale_j * matrix_j``, with

        * ``dK/dlog sigma_k^2 = 1 * K_SE`` (the given ``K_SE`` itself, not a copy),
        * ``dK/dlog l = (1 / (2 l)) * (K_SE * D)``,
        * ``dK/dlog sigma_n^2 = sigma_n^2 * I`` (``matrix`` is ``None``: the identity is not formed).

        Keeping the scale apart lets the likelihood apply it to scalar traces instead of ``n^2``
        entries.
        """
        return ((1.0, K_se), (self._half_inv_l, K_se * D), (self._sn2, None))

    def covariance_gradient(self, X: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Training covariance and its gradient w.r.t. :attr:`theta` (dense, for checks and plots).

        Returns
        -------
        K : ndarray of shape (n, n)
            ``K_SE(X, X) + sigma_n^2 I``.
        dK : ndarray of shape (n, n, 3)
            ``dK[..., j] = dK / dtheta_j`` (scikit-learn's ``eval_gradient`` layout; note that
            scikit-learn's RBF entry is w.r.t. ``log(length) = log(l) / 2``, i.e. twice ours).
        """
        X2 = validation.finite_array("X", X, ndim=2)
        D = sq_dists(X2, X2)
        K_se = self.se_from_sq_dists(D)
        n = X2.shape[0]
        dK = np.empty((n, n, 3))
        for j, (scale, M) in enumerate(self.gradient_from_sq_dists(D, K_se)):
            dK[..., j] = scale * (np.eye(n) if M is None else M)
        K = K_se.copy()
        K.flat[:: n + 1] += self._sn2
        return K, dK

    # ---------------------------------------------- one-GEMM evaluation (GP hot paths)
    # The exponent log(sigma_k^2) - |x - q|^2 / (2 l) of every training point x against a query q is
    # one product of augmented rows [x / l, h(x), 1] with [q, 1, h(q)], where
    # h(v) = 0.5 log(sigma_k^2) - |v|^2 / (2 l) (x and q centred by the same offset).
    def half_log_exponent(self, sq_norm: float | FloatArray) -> Any:
        """``h = 0.5 log(sigma_k^2) - sq_norm / (2 l)`` for squared (centred) norms."""
        return 0.5 * self._log_sk2 - self._half_inv_l * sq_norm

    def training_rows(self, Xc: FloatArray, out: FloatArray) -> None:
        """Write augmented training rows ``[x / l, h(x), 1]`` of centred ``Xc`` into ``out`` (n, d + 2)."""
        d = Xc.shape[1]
        qq = np.einsum("ij,ij->i", Xc, Xc)
        check_coordinate_scale(float(qq.max(initial=0.0)), self._l, Xc)
        np.multiply(Xc, self._inv_l, out=out[:, :d])
        out[:, d] = self.half_log_exponent(qq)
        out[:, d + 1] = 1.0

    def query_row(self, qc: FloatArray) -> FloatArray:
        """Augmented centred query ``[q, 1, h(q)]`` (d + 2,); raises on non-finite or too large ``q``."""
        d = qc.shape[0]
        qa = np.empty(d + 2)
        qa[:d] = qc
        qq = float(qc @ qc)
        if not qq * self._half_inv_l <= _SAFE:  # NaN/inf in q propagate into |q|^2: a free check
            if not np.isfinite(qc).all():
                raise ValueError("X contains NaN or infinity")
            check_coordinate_scale(qq, self._l, qc)
        qa[d] = 1.0
        qa[d + 1] = 0.5 * self._log_sk2 - self._half_inv_l * qq
        return qa

    def query_rows(self, Qc: FloatArray) -> FloatArray:
        """Augmented centred queries ``[q, 1, h(q)]`` of shape ``(b, d + 2)`` (inputs finite)."""
        b, d = Qc.shape
        qq = np.einsum("ij,ij->i", Qc, Qc)
        check_coordinate_scale(float(qq.max(initial=0.0)), self._l, Qc)
        Qa = np.empty((b, d + 2))
        Qa[:, :d] = Qc
        Qa[:, d] = 1.0
        Qa[:, d + 1] = self.half_log_exponent(qq)
        return Qa

    def exp_exponent(self, E: FloatArray) -> FloatArray:
        """In place: exponent ``log(sigma_k^2) - D / (2 l)`` -> kernel value ``sigma_k^2 exp(-D / (2 l))``.

        Clipping the exponent at ``log(sigma_k^2)`` is clipping round-off negatives of ``D`` to 0.
        """
        np.minimum(E, self._log_sk2, out=E)
        np.exp(E, out=E)
        return E


def squared_exponential(
    A: ArrayLike, B: ArrayLike, signal_variance: float, squared_length_scale: float
) -> FloatArray:
    """Squared-exponential covariance ``sigma_k^2 exp(-|a - b|^2 / (2 l))`` (no noise term).

    Parameters
    ----------
    A : array_like of shape (Na, d)
    B : array_like of shape (Nb, d)
    signal_variance : float
        ``sigma_k^2`` (> 0).
    squared_length_scale : float
        The paper's ``l`` (> 0), a *squared* length (scikit-learn's RBF ``length_scale`` is ``sqrt(l)``).

    Returns
    -------
    ndarray of shape (Na, Nb)
    """
    return SquaredExponential(signal_variance, squared_length_scale)(A, B)
