"""Reshaped Dynamical Systems (paper Sec. II-III): ``xdot = f(x) + s u(x)`` with the clock ``s``.

``u`` is a Gaussian process trained on ``(x_d, xdot_d - f(x_d))`` (Eq. train_ds), either in batch
(:meth:`RDS.fit`) or incrementally with the sparsity rule of Eq. (cost) (:meth:`RDS.partial_fit`).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.clock import Clock
from rds_gym.ds import DynamicalSystem, ds_from_config
from rds_gym.ds.base import check_points
from rds_gym.gp import GaussianProcess

FORMAT = "rds-gym/RDS"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Rollout:
    """An integrated trajectory batch: ``t`` ``(T,)``, ``x``/``xdot`` ``(N, T, d)``, clock ``s`` ``(T,)``."""

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    s: np.ndarray
    converged: np.ndarray
    """``(N,)`` whether each trajectory ended within ``tol`` of the goal."""


def _as_demos(demos: Any) -> list:
    if hasattr(demos, "pos"):
        return [demos]
    demos = list(demos)
    if not demos:
        raise ValueError("no demonstrations given")
    return demos


def _demo_arrays(demo: Any, dim: int) -> tuple[np.ndarray, np.ndarray]:
    if not (hasattr(demo, "pos") and hasattr(demo, "vel")):
        raise TypeError(f"a demonstration needs 'pos' and 'vel' arrays, got {type(demo).__name__}")
    pos, _ = check_points(demo.pos, dim, "demonstration pos")
    vel, _ = check_points(demo.vel, dim, "demonstration vel")
    if pos.shape[0] == 0:
        raise ValueError("empty demonstration: pos has no samples")
    if pos.shape != vel.shape:
        raise ValueError(f"demonstration pos {pos.shape} and vel {vel.shape} differ in shape")
    return pos, vel


class RDS:
    """A reshaped DS ``xdot = f(x) + s u(x)``, ``sdot = alpha (s_hat - s)`` (paper Eqs. resh_ds_2, clock).

    Globally asymptotically stable whenever ``base_ds`` is (Theorem 1): ``s`` decays to 0 after
    ``t_f`` whatever ``u`` is, so every rollout ends on the base DS's goal.

    Parameters
    ----------
    base_ds : the original DS ``f`` (anything with ``__call__``, ``goal``, ``dim``).
    signal_variance, length_scale, noise_variance : the GP hyper-parameters σ_k², l, σ_n² of
        Eq. (se_rbf); ``l`` multiplies the squared distance (a squared length scale).
    c_bar : sparsity threshold of Eq. (cost), in velocity units; ``partial_fit`` keeps a point only
        if the current prediction misses its target by more than ``c_bar``.
    alpha, t_f, s0 : the clock (see :class:`rds_gym.clock.Clock`).
    optimize_hyperparameters : if true, :meth:`fit` first maximises the GP's log marginal likelihood
        on the training data (paper Sec. V-A); ``partial_fit`` always keeps them fixed.
    n_restarts, random_state : for that optimisation.
    relative_length_bounds : ``(low, high)`` bounds of the optimised length ``sqrt(l)`` as fractions
        of the diagonal of the training inputs' bounding box. Bounding it keeps the GP local, as
        the method needs (``u -> 0`` away from the demonstrations, paper Sec. III-B): unbounded,
        the likelihood sometimes prefers a length far larger than the data, a near-global ``u``.

    Attributes
    ----------
    gp_ : the fitted :class:`~rds_gym.gp.GaussianProcess` (``None`` until data is given).
    n_kept_, n_offered_ : points kept / offered by the last ``fit`` or ``partial_fit`` call.
    """

    def __init__(
        self,
        base_ds: DynamicalSystem,
        *,
        signal_variance: float = 1.0,
        length_scale: float = 1.0,
        noise_variance: float = 0.1,
        c_bar: float = 0.0,
        alpha: float = 10.0,
        t_f: float = 10.0,
        s0: float = 1.0,
        optimize_hyperparameters: bool = False,
        n_restarts: int = 3,
        random_state: int | None = 0,
        relative_length_bounds: tuple[float, float] = (0.1, 0.3),
    ):
        for attr in ("goal", "dim"):
            if not hasattr(base_ds, attr):
                raise TypeError(f"base_ds must have a '{attr}' attribute (the DynamicalSystem protocol)")
        if not callable(base_ds):
            raise TypeError("base_ds must be callable: f(x) -> xdot")
        c_bar = float(c_bar)
        if not (np.isfinite(c_bar) and c_bar >= 0):
            raise ValueError(f"c_bar must be a finite number >= 0, got {c_bar}")
        self.base_ds = base_ds
        self.c_bar = c_bar
        self.clock = Clock(alpha=alpha, t_f=t_f, s0=s0)
        self.optimize_hyperparameters = bool(optimize_hyperparameters)
        self.n_restarts = int(n_restarts)
        self.random_state = random_state
        lo, hi = map(float, relative_length_bounds)
        if not (np.isfinite(hi) and 0 < lo < hi):
            raise ValueError(
                f"relative_length_bounds must satisfy 0 < low < high, got {relative_length_bounds}"
            )
        self.relative_length_bounds = (lo, hi)
        # Validates the hyper-parameters now, not at the first fit.
        self._gp_template = GaussianProcess(
            signal_variance=signal_variance, length_scale=length_scale, noise_variance=noise_variance
        )
        self.gp_: GaussianProcess | None = None
        self.n_kept_ = 0
        self.n_offered_ = 0

    # -- the paper's quantities ----------------------------------------------------------------
    @property
    def dim(self) -> int:
        return int(self.base_ds.dim)

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.base_ds.goal, dtype=float)

    @property
    def alpha(self) -> float:
        return self.clock.alpha

    @property
    def t_f(self) -> float:
        return self.clock.t_f

    @property
    def n_train(self) -> int:
        return 0 if self.gp_ is None else int(self.gp_.n_train_)

    def training_data(self, demos: Any) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (train_ds): inputs ``x_d`` and targets ``xdot_d - f(x_d)`` of all given demonstrations."""
        xs, ys = [], []
        for demo in _as_demos(demos):
            pos, vel = _demo_arrays(demo, self.dim)
            xs.append(pos)
            ys.append(vel - self.base_ds(pos))
        return np.concatenate(xs), np.concatenate(ys)

    def reshaping_input(self, x: np.ndarray) -> np.ndarray:
        """``u(x)``, the GP mean; zero before any demonstration was given.

        ``x`` is ``(N, d)`` or a single ``(d,)`` point; the single point takes the GP's fast path
        (this is the control-loop call).
        """
        arr = np.asarray(x, dtype=float)
        if arr.shape == (self.dim,):
            if not np.isfinite(arr).all():
                raise ValueError("x contains NaN or inf")
            return np.zeros(self.dim) if self.gp_ is None else self.gp_.predict(arr)
        pts, single = check_points(arr, self.dim)
        u = self._u(pts)
        return u[0] if single else u

    def _u(self, pts: np.ndarray) -> np.ndarray:
        # Unchecked (N, d) version for callers that validated already (velocity, rollout).
        return np.zeros_like(pts) if self.gp_ is None else self.gp_.predict(pts)

    def velocity(self, x: np.ndarray, s: float | np.ndarray = 1.0) -> np.ndarray:
        """Eq. (resh_ds_2): ``f(x) + s u(x)``; ``s`` a scalar or one value per row of ``x``."""
        pts, single = check_points(x, self.dim)
        s = np.asarray(s, dtype=float)
        if s.ndim == 1:
            s = s[:, None]
        v = self.base_ds(pts) + s * self._u(pts)
        return v[0] if single else v

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The reshaped field with the clock on (``s = 1``)."""
        return self.velocity(x, 1.0)

    # -- learning -------------------------------------------------------------------------------
    def _new_gp(self) -> GaussianProcess:
        return GaussianProcess(**self._gp_template.get_params())

    def fit(self, demos: Any) -> RDS:
        """Learn ``u`` from all points of ``demos`` (no sparsity), replacing any previous data."""
        X, Y = self.training_data(demos)
        gp = self._new_gp()
        if self.optimize_hyperparameters:
            extent = float(np.linalg.norm(np.ptp(X, axis=0)))
            if extent == 0.0:
                raise ValueError("cannot optimise the length scale: all demonstration points coincide")
            lo, hi = self.relative_length_bounds
            bounds = ((1e-4, 1e8), ((lo * extent) ** 2, (hi * extent) ** 2), (1e-6, 1e6))
            gp.optimize_hyperparameters(
                X, Y, n_restarts=self.n_restarts, bounds=bounds, random_state=self.random_state
            )
        else:
            gp.fit(X, Y)
        self.gp_ = gp
        self.n_kept_ = self.n_offered_ = X.shape[0]
        return self

    def partial_fit(self, demos: Any) -> RDS:
        """Add demonstration points one by one with the sparsity rule of Eq. (cost).

        A point ``(x, y = xdot - f(x))`` enters the training set only if
        ``|y - u_hat(x)| > c_bar``, where ``u_hat`` is the prediction from the points already kept
        (the hyper-parameters stay fixed). ``n_kept_`` / ``n_offered_`` report the outcome.
        """
        X, Y = self.training_data(demos)
        gp = self.gp_ if self.gp_ is not None else self._new_gp()
        fitted = self.gp_ is not None
        kept = 0
        for x, y in zip(X, Y, strict=True):
            u_hat = gp.predict(x) if fitted else np.zeros_like(y)
            if np.linalg.norm(y - u_hat) > self.c_bar:
                gp.add(x, y)
                fitted = True
                kept += 1
        if fitted:
            self.gp_ = gp
        self.n_kept_, self.n_offered_ = kept, X.shape[0]
        return self

    # -- simulation -----------------------------------------------------------------------------
    def rollout(
        self,
        x0: np.ndarray,
        dt: float = 0.01,
        duration: float | None = None,
        tol: float = 1e-3,
    ) -> Rollout:
        """Integrate state and clock together from a batch of start points (RK4 for ``x``, exact ``s``).

        Parameters
        ----------
        x0 : ``(N, d)`` or ``(d,)`` start points.
        dt : integration step (s).
        duration : time limit (s); default ``t_f + 10 s``.
        tol : stop as soon as every trajectory is within ``tol`` of the goal, with ``t > t_f`` or at
            rest, so a trajectory passing near the goal while ``u`` is still on is not cut short.
        """
        pts, _ = check_points(x0, self.dim, "x0")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive finite number, got {dt}")
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be a positive finite number, got {tol}")
        if duration is None:
            duration = self.t_f + 10.0
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be a positive finite number, got {duration}")
        n_steps = int(np.ceil(duration / dt))
        goal = self.goal
        clk = self.clock
        x = pts.copy()
        vel = self.velocity(x, float(clk.value(0.0)))
        ts, xs, vs = [0.0], [x], [vel]
        for k in range(n_steps):
            t = k * dt  # not accumulated: no drift over long rollouts
            s_mid, s1 = clk.value(np.array([t + 0.5 * dt, t + dt]))
            k1 = vel
            k2 = self.velocity(x + 0.5 * dt * k1, s_mid)
            k3 = self.velocity(x + 0.5 * dt * k2, s_mid)
            k4 = self.velocity(x + dt * k3, s1)
            x = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f"rollout diverged at t={t + dt:.3f} s; reduce dt")
            vel = self.velocity(x, s1)
            ts.append(t + dt)
            xs.append(x)
            vs.append(vel)
            near = np.linalg.norm(x - goal, axis=1) < tol
            if np.all(near) and (t + dt > clk.t_f or np.all(np.linalg.norm(vel, axis=1) < tol)):
                break
        t_arr = np.asarray(ts)
        x_arr = np.stack(xs, axis=1)
        converged = np.linalg.norm(x_arr[:, -1] - goal, axis=1) < tol
        return Rollout(t=t_arr, x=x_arr, xdot=np.stack(vs, axis=1), s=clk.value(t_arr), converged=converged)

    # -- persistence ----------------------------------------------------------------------------
    def _config(self) -> dict:
        base_cfg = getattr(self.base_ds, "to_config", None)
        if base_cfg is None:
            raise TypeError(f"cannot save: {type(self.base_ds).__name__} has no to_config()")
        gp = self.gp_ if self.gp_ is not None else self._gp_template
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "base_ds": base_cfg(),
            "gp": gp.get_params(),
            "gp_template": self._gp_template.get_params(),
            "clock": self.clock.to_config(),
            "c_bar": self.c_bar,
            "fitted": self.gp_ is not None,
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model to ``path`` (``.npz``: arrays plus a JSON header, SHA-256 over both).

        No pickle is involved. The file is written to a temporary file and renamed, so an existing
        file at ``path`` is only replaced by a complete one.
        """
        path = Path(path)
        cfg = self._config()
        if self.gp_ is not None:
            X = np.asarray(self.gp_.X_train_, float)
            Y = np.asarray(self.gp_.Y_train_, float).reshape(X.shape[0], -1)
        else:
            X, Y = np.zeros((0, self.dim)), np.zeros((0, self.dim))
        cfg["sha256"] = _digest(cfg, X, Y)
        header = np.frombuffer(json.dumps(cfg, sort_keys=True).encode(), dtype=np.uint8)
        fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, header=header, X=X, Y=Y)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> RDS:
        """Read a model written by :meth:`save`; a corrupted or tampered file raises ``ValueError``."""
        path = Path(path)
        bad = f"{path} is not a valid rds-gym RDS model file"
        try:
            with np.load(path, allow_pickle=False) as data:
                header = bytes(data["header"].astype(np.uint8)).decode()
                X = np.array(data["X"], dtype=float)
                Y = np.array(data["Y"], dtype=float)
            cfg = json.loads(header)
        except FileNotFoundError:
            raise
        except Exception as exc:
            raise ValueError(f"{bad}: {exc}") from exc
        if not isinstance(cfg, dict) or cfg.get("format") != FORMAT:
            raise ValueError(f"{bad}: unknown format {cfg.get('format') if isinstance(cfg, dict) else cfg!r}")
        if cfg.get("version") != FORMAT_VERSION:
            raise ValueError(
                f"{bad}: format version {cfg.get('version')}, this rds-gym reads {FORMAT_VERSION}"
            )
        if cfg.get("sha256") != _digest(cfg, X, Y):
            raise ValueError(f"{bad}: checksum mismatch, the header or the training data were modified")
        try:
            base = ds_from_config(cfg["base_ds"])
            tmpl, clk = cfg["gp_template"], cfg["clock"]
            model = cls(
                base,
                c_bar=cfg["c_bar"],
                alpha=clk["alpha"],
                t_f=clk["t_f"],
                s0=clk["s0"],
                signal_variance=tmpl["signal_variance"],
                length_scale=tmpl["length_scale"],
                noise_variance=tmpl["noise_variance"],
            )
            if cfg["fitted"]:
                gp = GaussianProcess(**cfg["gp"])
                gp.fit(X, Y)
                model.gp_ = gp
                model.n_kept_ = model.n_offered_ = X.shape[0]
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{bad}: missing or malformed field {exc}") from exc
        return model

    def __repr__(self) -> str:
        return f"RDS(base_ds={self.base_ds!r}, c_bar={self.c_bar}, {self.clock!r}, n_train={self.n_train})"


def _digest(cfg: dict, X: np.ndarray, Y: np.ndarray) -> str:
    """SHA-256 over the header (without its own checksum) and the arrays: detects any edit."""
    h = hashlib.sha256()
    header = {k: v for k, v in cfg.items() if k != "sha256"}
    h.update(json.dumps(header, sort_keys=True).encode())
    for a in (X, Y):
        a = np.ascontiguousarray(a, dtype="<f8")
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()
