"""The linear DS ``xdot = -A (x - goal)``, the paper's original system ``xdot = -3 x``."""

from __future__ import annotations

import numpy as np

from rds_gym.ds.base import check_points


class LinearDS:
    """``xdot = -A (x - goal)``: globally asymptotically stable iff all eigenvalues of ``A`` have
    positive real part.

    Parameters
    ----------
    gain : positive scalar, or ``(d, d)`` matrix ``A`` whose eigenvalues all have positive real part.
    goal : ``(d,)`` equilibrium; default the origin of ``dim`` dimensions.
    dim : dimension, needed only when ``goal`` is not given and ``gain`` is a scalar.
    """

    def __init__(
        self, gain: float | np.ndarray = 3.0, goal: np.ndarray | None = None, dim: int | None = None
    ):
        if goal is None:
            if dim is None:
                dim = np.shape(gain)[0] if np.ndim(gain) == 2 else 2
            goal = np.zeros(int(dim))
        goal = np.asarray(goal, dtype=float)
        if goal.ndim != 1 or goal.size == 0 or not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be a finite non-empty vector, got {goal!r}")
        d = goal.size
        gain_arr = np.asarray(gain, dtype=float)
        if gain_arr.ndim == 0:
            if not (np.isfinite(gain_arr) and gain_arr > 0):
                raise ValueError(f"scalar gain must be positive and finite, got {gain}")
            A = float(gain_arr) * np.eye(d)
        elif gain_arr.shape == (d, d):
            if not np.all(np.isfinite(gain_arr)):
                raise ValueError("gain matrix contains NaN or inf")
            eig = np.linalg.eigvals(gain_arr)
            if np.any(eig.real <= 0):
                raise ValueError(
                    "gain matrix A is not stable: xdot = -A(x - goal) needs every eigenvalue of A "
                    f"to have positive real part, got eigenvalues {np.round(eig, 6)}"
                )
            A = gain_arr.copy()
        else:
            raise ValueError(f"gain must be a scalar or a ({d}, {d}) matrix, got shape {gain_arr.shape}")
        self._A = A
        self._goal = goal

    @property
    def A(self) -> np.ndarray:
        return self._A.copy()

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    @property
    def dim(self) -> int:
        return self._goal.size

    def __call__(self, x: np.ndarray) -> np.ndarray:
        pts, single = check_points(x, self.dim)
        v = -(pts - self._goal) @ self._A.T
        return v[0] if single else v

    def to_config(self) -> dict:
        return {"type": "LinearDS", "A": self._A.tolist(), "goal": self._goal.tolist()}

    @classmethod
    def from_config(cls, cfg: dict) -> LinearDS:
        return cls(gain=np.asarray(cfg["A"], dtype=float), goal=np.asarray(cfg["goal"], dtype=float))

    def __repr__(self) -> str:
        return f"LinearDS(A={self._A.tolist()}, goal={self._goal.tolist()})"
