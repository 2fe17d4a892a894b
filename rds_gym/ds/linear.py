"""The linear DS ``xdot = -A (x - goal)``, the paper's original system ``xdot = -3 x``."""

from __future__ import annotations

import numpy as np

from rds_gym import persistence, validation


@persistence.register("LinearDS")
class LinearDS:
    """``xdot = -A (x - goal)``: globally asymptotically stable iff all eigenvalues of ``A`` have
    positive real part.

    Parameters
    ----------
    gain : positive scalar, or ``(d, d)`` matrix ``A`` whose eigenvalues all have positive real part.
    goal : ``(d,)`` equilibrium; default the origin of ``dim`` dimensions.
    dim : dimension, needed only when ``goal`` is not given and ``gain`` is a scalar (default 2).
    """

    def __init__(
        self, gain: float | np.ndarray = 3.0, goal: np.ndarray | None = None, dim: int | None = None
    ):
        if goal is None:
            if dim is None:
                dim = np.shape(gain)[0] if np.ndim(gain) == 2 else 2
            goal = np.zeros(validation.positive_int("dim", dim))
        goal = validation.finite_array("goal", goal, ndim=1)
        if goal.size == 0:
            raise ValueError("goal must be a non-empty vector")
        d = goal.size
        if np.ndim(gain) == 0:
            A = validation.positive("gain", gain) * np.eye(d)
        else:
            gain_arr = validation.finite_array("gain", gain)
            if gain_arr.shape != (d, d):
                raise ValueError(f"gain must be a scalar or a ({d}, {d}) matrix, got shape {gain_arr.shape}")
            eig = np.linalg.eigvals(gain_arr)
            if np.any(eig.real <= 0):
                raise ValueError(
                    "gain matrix A is not stable: xdot = -A(x - goal) needs every eigenvalue of A "
                    f"to have positive real part, got eigenvalues {np.round(eig, 6)}"
                )
            A = gain_arr.copy()
        self._A = A
        self._goal = goal.copy()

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
        pts, single = validation.points(x, self.dim)
        v = -(pts - self._goal) @ self._A.T
        return v[0] if single else v

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``df/dx = -A`` everywhere: ``(d, d)`` for a point, ``(N, d, d)`` for a batch."""
        pts, single = validation.points(x, self.dim)
        J = np.broadcast_to(-self._A, (pts.shape[0], self.dim, self.dim)).copy()
        return J[0] if single else J

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        return {}, {"A": self._A, "goal": self._goal}

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> LinearDS:
        return cls(gain=arrays["A"], goal=arrays["goal"])

    def __repr__(self) -> str:
        return f"LinearDS(A={self._A.tolist()}, goal={self._goal.tolist()})"
