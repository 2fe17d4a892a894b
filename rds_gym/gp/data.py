"""A Gaussian process's training data: checked float arrays in, read-only views out.

:func:`validate_xy` is the one check of ``(X, Y)`` for fitting (:meth:`~rds_gym.gp.GaussianProcess.fit`)
and hyper-parameter fitting (:mod:`rds_gym.gp.hyperparameters`); :func:`readonly` gives the views a
fitted model exposes of its live buffers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FloatArray", "readonly", "validate_xy"]

FloatArray = NDArray[np.float64]


def _as_float_array(name: str, value: ArrayLike) -> FloatArray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None


def validate_xy(X: ArrayLike, Y: ArrayLike) -> tuple[FloatArray, FloatArray, bool]:
    """Training data as float arrays ``(n, d)``, ``(n, m)`` and whether ``Y`` was 1-D."""
    X2 = _as_float_array("X", X)
    Y2 = _as_float_array("Y", Y)
    if X2.ndim != 2:
        raise ValueError(f"X must be a 2-D array of shape (n_samples, n_features), got shape {X2.shape}")
    if X2.shape[0] == 0:
        raise ValueError("X is empty: at least one training sample is required")
    if X2.shape[1] == 0:
        raise ValueError("X has no features: at least one input dimension is required")
    if Y2.ndim not in (1, 2):
        raise ValueError(f"Y must be 1-D (n,) or 2-D (n, m), got shape {Y2.shape}")
    if Y2.shape[0] != X2.shape[0]:
        raise ValueError(
            f"X and Y have inconsistent numbers of samples: X has {X2.shape[0]}, Y has {Y2.shape[0]}"
        )
    if Y2.ndim == 2 and Y2.shape[1] == 0:
        raise ValueError("Y has no output columns: at least one output is required")
    if not np.isfinite(X2).all():
        raise ValueError("X contains NaN or infinity")
    if not np.isfinite(Y2).all():
        raise ValueError("Y contains NaN or infinity")
    y_1d = Y2.ndim == 1
    return X2, (Y2[:, None] if y_1d else Y2), y_1d


def readonly(a: FloatArray) -> FloatArray:
    v = a.view()
    v.flags.writeable = False  # views into live buffers: mutation would corrupt the model
    return v
