"""The one home of input checks: every public entry point validates through these functions.

Each raises ``ValueError`` (or ``TypeError`` for a wrong kind of object) with a message that names
the offending argument and what was expected, so a user never sees a raw numpy or float() error.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "real",
    "positive",
    "non_negative",
    "positive_int",
    "non_negative_int",
    "in_range",
    "points",
    "finite_array",
    "vector",
    "options_mapping",
    "choice",
]


def real(name: str, value: Any) -> float:
    """``value`` as a finite float; strings, ``None``, bools and NaN/inf are refused by name."""
    if isinstance(value, bool) or isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    """A finite float ``> 0``."""
    v = real(name, value)
    if not v > 0:
        raise ValueError(f"{name} must be a positive number (> 0), got {value!r}")
    return v


def non_negative(name: str, value: Any) -> float:
    """A finite float ``>= 0``."""
    v = real(name, value)
    if not v >= 0:
        raise ValueError(f"{name} must be a number >= 0, got {value!r}")
    return v


def in_range(name: str, value: Any, low: float, high: float) -> float:
    """A finite float in the closed interval ``[low, high]``."""
    v = real(name, value)
    if not low <= v <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")
    return v


def _integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, float, np.floating)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, (float, np.floating)) and not (math.isfinite(value) and float(value).is_integer()):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    return int(value)


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """An integer ``>= minimum`` (default 1); ``2.0`` is accepted, ``2.5``, ``True`` and ``'2'`` are not."""
    v = _integer(name, value)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return v


def non_negative_int(name: str, value: Any) -> int:
    """An integer ``>= 0``."""
    return positive_int(name, value, minimum=0)


def finite_array(name: str, value: Any, ndim: int | None = None) -> np.ndarray:
    """A float array with only finite entries (optionally of ``ndim`` dimensions)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def vector(name: str, value: Any, dim: int) -> np.ndarray:
    """A finite float ``(dim,)`` vector."""
    arr = finite_array(name, value)
    if arr.shape != (dim,):
        raise ValueError(f"{name} must have shape ({dim},), got {arr.shape}")
    return arr


def points(value: Any, dim: int, name: str = "x") -> tuple[np.ndarray, bool]:
    """``value`` as a finite float ``(N, dim)`` array, and whether a single ``(dim,)`` point was given."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}) or ({dim},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr, single


def options_mapping(name: str, value: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    """``None`` or a mapping whose keys are all in ``allowed`` (unknown keys are refused, not ignored)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a dict or None, got {type(value).__name__}")
    unknown = sorted(set(map(str, value)) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {name} {unknown}; allowed: {list(allowed)}")
    return dict(value)


def choice(name: str, value: Any, allowed: tuple[str, ...] | list[str]) -> str:
    """A string among ``allowed``; the error lists them."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"unknown {name} {value!r}; choose one of {list(allowed)}")
    return value
