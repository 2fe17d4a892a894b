"""Rotations in 2-D (an angle) and 3-D (an axis-angle vector), the parametrisation LMDS learns
(:mod:`rds_gym.generators.lmds`): the rotation taking one direction to another, applying rotations to
vectors, their matrices. In ``n > 3`` dimensions a rotation has no unique parametrisation (paper
Sec. V-C), hence :data:`SUPPORTED_DIMS`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SUPPORTED_DIMS", "check_dim", "rotation_targets", "rotate", "rotation_matrices"]

SUPPORTED_DIMS = (2, 3)
"""LMDS is defined where a rotation has a simple parametrisation: an angle (2-D), an axis-angle (3-D)."""


def check_dim(dim: int) -> int:
    if dim not in SUPPORTED_DIMS:
        raise ValueError(
            f"LMDS is defined in 2-D (a rotation angle) and 3-D (an axis-angle) only, got dim={dim}: in "
            f"n > 3 dimensions a rotation needs n(n-1)/2 parameters and has no unique parametrisation "
            "(paper Sec. V-C); use RDS there"
        )
    return dim


def rotation_targets(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rotation taking direction ``f`` to direction ``v``, row by row.

    2-D: ``(N, 1)`` signed angles in ``(-pi, pi]``; 3-D: ``(N, 3)`` rotation vectors
    ``theta * axis`` with ``theta`` in ``[0, pi]`` and ``axis = f x v / |f x v|`` (for antiparallel
    ``f``, ``v`` any axis perpendicular to ``f``). A zero ``v`` gives the zero rotation.
    """
    f = np.atleast_2d(np.asarray(f, dtype=float))
    v = np.atleast_2d(np.asarray(v, dtype=float))
    d = check_dim(f.shape[1])
    dot = np.einsum("ij,ij->i", f, v)
    if d == 2:
        cross = f[:, 0] * v[:, 1] - f[:, 1] * v[:, 0]
        return np.arctan2(cross, dot)[:, None]
    c = np.cross(f, v)
    s = np.linalg.norm(c, axis=1)
    theta = np.arctan2(s, dot)
    out = np.zeros_like(f)
    scale = np.linalg.norm(f, axis=1) * np.linalg.norm(v, axis=1)
    regular = s > 1e-12 * scale
    out[regular] = c[regular] * (theta[regular] / s[regular])[:, None]
    anti = ~regular & (dot < 0)
    if np.any(anti):
        # theta = pi about any axis perpendicular to f: the coordinate axis least aligned with f.
        fa = f[anti]
        e = np.eye(3)[np.argmin(np.abs(fa), axis=1)]
        axis = np.cross(fa, e)
        out[anti] = np.pi * axis / np.linalg.norm(axis, axis=1, keepdims=True)
    return out


def _sinc(x: np.ndarray) -> np.ndarray:
    return np.sinc(x / np.pi)  # sin(x) / x, smooth at 0


def rotate(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Apply the rotations ``r`` (2-D: ``(N, 1)`` angles; 3-D: ``(N, 3)`` rotation vectors) to ``v``.

    3-D by Rodrigues' formula written without dividing by ``|r|``:
    ``R v = v cos t + (r x v) sin(t)/t + r (r.v) (1 - cos t)/t^2``, ``t = |r|``.
    """
    d = v.shape[1]
    if d == 2:
        c, s = np.cos(r[:, 0]), np.sin(r[:, 0])
        return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)
    t = np.linalg.norm(r, axis=1)
    half = 0.5 * _sinc(0.5 * t) ** 2  # (1 - cos t) / t^2
    rv = np.einsum("ij,ij->i", r, v)
    return np.cos(t)[:, None] * v + _sinc(t)[:, None] * np.cross(r, v) + (half * rv)[:, None] * r


def rotation_matrices(r: np.ndarray, dim: int) -> np.ndarray:
    """``(N, dim, dim)`` rotation matrices of the rotations ``r`` (see :func:`rotate`)."""
    r = np.atleast_2d(np.asarray(r, dtype=float))
    n = r.shape[0]
    cols = [rotate(r, np.broadcast_to(e, (n, dim)).copy()) for e in np.eye(dim)]
    return np.stack(cols, axis=2)
