"""Locally Modulated Dynamical Systems (Kronander, Khansari-Zadeh & Billard, RAS 2015), the paper's
comparison method (Sec. IV, Table I).

A base system ``f`` is *modulated*: ``xdot = M(x) f(x)`` with ``M(x) = (1 + kappa(x)) R(theta(x))``,
a rotation ``R`` times a positive speed scaling. The rotation and the scaling are Gaussian processes
on the demonstrations, trained on what each demonstrated point asks for:

* ``theta_d``: the rotation taking ``f(x_d)`` into the direction of ``xdot_d`` -- in 2-D the signed
  angle (one number), in 3-D the axis-angle vector ``theta * axis`` (three numbers);
* ``kappa_d = |xdot_d| / |f(x_d)| - 1``: the speed ratio.

Local regression makes both GP means vanish away from the data, so ``M -> I`` there and the
modulated system is its base system. ``M`` is never singular (a rotation times a positive scalar),
so the modulation adds no equilibrium where ``f(x) != 0``; but LMDS is only *locally* stable: the
goal stays asymptotically stable if no data (no modulation) lies near it -- which is why the paper's
accuracy protocol drops the last 10 points of each demonstration -- and nothing forbids a modulated
trajectory from circling far from the goal. There is no global guarantee like RDS's clock.

Choices the LMDS paper leaves open (documented where they act):

* the speed GP regresses ``kappa' = ln(1 + kappa) = ln(|xdot_d| / |f(x_d)|)``, and ``1 + kappa(x) =
  exp(kappa'(x))``: positive by construction (``M`` keeps full rank, the LMDS paper's ``kappa > -1``)
  and ``-> 1`` where the GP mean vanishes. The ratio is clipped into ``speed_ratio_bounds`` (default
  ``[0.01, 100]``, i.e. ``|kappa'| <= 4.6``, the order of the angle targets ``|theta| <= pi``): a
  demonstration starting at rest asks for a ratio of ~0 there, an unbounded logarithm would let
  such points dominate the regression;
* points where ``|f(x_d)|`` vanishes (relative to the demonstration's speeds) define no rotation or
  ratio and are skipped (``n_skipped_``);
* in 2-D the angles are unwrapped along each demonstration (a path whose required rotation crosses
  +-pi would otherwise have neighbouring targets ``pi - e`` and ``-pi + e``, which the GP averages to
  a zero rotation), and each demonstration is moved by a multiple of 2 pi onto the branch of the data
  before it (the first onto the branch whose median lies in [-pi, pi]); in 3-D the rotation vector is
  taken with ``|theta| <= pi`` (no unwrapping);
* one GP for the rotation (1 or 3 outputs) and one for the speed, each with its own hyper-parameters
  (ML-II as in :meth:`rds_gym.generators.rds.RDS.fit`, length bounded relative to the data's extent); the
  signal variance is bounded too, by the range the targets can meaningfully take: ``pi^2`` for the
  rotation (a prior standard deviation of half a turn) and ``ln(max ratio)^2`` for the log speed.
  Unbounded, on LASA's CShape the likelihood picks ``sigma_k = 33 rad`` at the shortest allowed
  length and the mean rotation reaches 120 rad between the demonstrations (a chaotic field);
* incremental learning (:meth:`LMDS.partial_fit`) keeps a point if the modulated velocity misses
  the demonstrated one by more than ``c_bar``, the LMDS paper's error-driven rule.

Local stability at the goal: there ``f = 0`` and ``xdot ~ M(goal) J(goal) (x - goal)``; for the linear
base ``J = -k I`` the goal stays stable iff the rotation there is below 90 degrees. The GP means
vanish only approximately at the goal (its length is up to 0.3 x the data's extent): on the 26 LASA
shapes (paper protocol) ``|theta(goal)|`` is 7 degrees in the median and 48 at most, and every
Linear+LMDS reproduction converges.

Defined in 2-D and 3-D only: in ``n > 3`` dimensions a rotation needs ``n (n - 1) / 2`` parameters
with no unique parametrisation (paper Sec. V-C, the reason the paper's 6-D test uses RDS alone).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.generators.reshaping import Offer, Reshaping, bounds_pair, sparse_update, truncate
from rds_gym.generators.rotations import check_dim, rotate, rotation_matrices, rotation_targets
from rds_gym.gp import GaussianProcess
from rds_gym.learner import as_demos, demo_arrays

__all__ = ["LMDS"]

_SKIP_RTOL = 1e-9  # |f(x_d)| below this fraction of the demonstration's speeds: no direction to rotate


def _unwrap_demo(theta: np.ndarray, X: np.ndarray, X_ref: np.ndarray | None, theta_ref: np.ndarray | None):
    """2-D angles of one demonstration: unwrapped along it, then on the branch of the reference data."""
    th = np.unwrap(theta[:, 0])
    if X_ref is None or theta_ref is None or X_ref.shape[0] == 0:
        k = np.round(np.median(th) / (2 * np.pi))
    else:
        d2 = np.sum((X[:, None, :] - X_ref[None, :, :]) ** 2, axis=2)
        nearest = theta_ref[np.argmin(d2, axis=1), 0]
        k = np.round(np.median(th - nearest) / (2 * np.pi))
    return (th - 2 * np.pi * k)[:, None]


@persistence.register("LMDS")
class LMDS(Reshaping):
    """A locally modulated DS ``xdot = exp(kappa'(x)) R(theta(x)) f(x)`` (see the module docs).

    A learner (:meth:`fit`, :meth:`partial_fit`) and a :class:`~rds_gym.generators.base.MotionGenerator`:
    the state of an instance is its base's state (``k = 0`` for a DS base), passed through.

    Parameters
    ----------
    base_ds : the system ``f``: a :class:`~rds_gym.ds.DynamicalSystem` or a motion generator (its
        training targets are then taken with the base at its initial state), of dimension 2 or 3.
        With ``fit_base=True`` an unfitted learner (e.g. :class:`rds_gym.ds.seds.SEDS`).
    signal_variance, squared_length_scale, noise_variance : GP hyper-parameters (the paper's Eq.
        se_rbf; ``squared_length_scale`` is a squared length), the start of the optimisation if
        ``optimize_hyperparameters``, else used as they are; the same for both GPs.
    c_bar : :meth:`partial_fit`'s threshold (velocity units) on ``|xdot_d - M(x_d) f(x_d)|``.
    speed_ratio_bounds : ``(low, high)`` clip of the target ratio ``|xdot_d| / |f(x_d)|``
        (``0 < low < 1 < high``).
    optimize_hyperparameters : ML-II on the training data in :meth:`fit` (each GP on its own targets).
    n_restarts, random_state : for that optimisation.
    relative_length_bounds : bounds of the optimised length ``sqrt(l)`` as fractions of the diagonal
        of the training inputs' bounding box (as :class:`rds_gym.generators.rds.RDS`): keeps the GPs local.
    fit_base : :meth:`fit` first fits (a copy of) ``base_ds`` on the same demonstrations
        (SEDS+LMDS; ``base_ds`` is then the fitted copy); :meth:`partial_fit` fits it only if it
        is not fitted yet.

    Attributes
    ----------
    rotation_gp_, speed_gp_ : the fitted GPs (``None`` before any data).
    n_kept_, n_offered_, n_skipped_ : points kept / offered / skipped (``|f(x_d)| ~ 0``) by the last
        ``fit`` or ``partial_fit``.
    """

    def __init__(
        self,
        base_ds: Any,
        *,
        signal_variance: float = 1.0,
        squared_length_scale: float = 1.0,
        noise_variance: float = 0.1,
        c_bar: float = 0.0,
        speed_ratio_bounds: tuple[float, float] = (0.01, 100.0),
        optimize_hyperparameters: bool = True,
        n_restarts: int = 3,
        random_state: int | None = 0,
        relative_length_bounds: tuple[float, float] = (0.1, 0.3),
        fit_base: bool = False,
        **unknown: Any,
    ):
        super().__init__(
            base_ds,
            signal_variance=signal_variance,
            squared_length_scale=squared_length_scale,
            noise_variance=noise_variance,
            c_bar=c_bar,
            optimize_hyperparameters=optimize_hyperparameters,
            n_restarts=n_restarts,
            random_state=random_state,
            relative_length_bounds=relative_length_bounds,
            fit_base=fit_base,
            unknown=unknown,
        )
        if self._base is not None:
            check_dim(int(self._base.dim))
        lo, hi = bounds_pair("speed_ratio_bounds", speed_ratio_bounds)
        if not lo < 1.0 < hi:
            raise ValueError(f"speed_ratio_bounds must satisfy low < 1 < high, got {speed_ratio_bounds!r}")
        self.speed_ratio_bounds = (lo, hi)
        self.rotation_gp_: GaussianProcess | None = None
        self.speed_gp_: GaussianProcess | None = None
        self.n_kept_ = 0
        self.n_offered_ = 0
        self.n_skipped_ = 0

    def get_params(self) -> dict[str, Any]:
        """Every constructor parameter (scikit-learn style)."""
        params = self._shared_params()
        params["speed_ratio_bounds"] = self.speed_ratio_bounds
        return params

    @property
    def n_train(self) -> int:
        return 0 if self.rotation_gp_ is None else int(self.rotation_gp_.n_train_)

    # -- the modulation -----------------------------------------------------------------------
    def _rotation(self, pts: np.ndarray) -> np.ndarray:
        m = 1 if self.dim == 2 else 3
        if self.rotation_gp_ is None:
            return np.zeros((pts.shape[0], m))
        return np.asarray(self.rotation_gp_.predict(pts), dtype=float).reshape(pts.shape[0], m)

    def _log_speed(self, pts: np.ndarray) -> np.ndarray:
        if self.speed_gp_ is None:
            return np.zeros(pts.shape[0])
        return np.asarray(self.speed_gp_.predict(pts), dtype=float).reshape(pts.shape[0])

    def rotation(self, x: np.ndarray) -> np.ndarray:
        """``theta(x)``, the rotation GP's mean: ``(N, 1)`` angles (2-D) or ``(N, 3)`` rotation vectors."""
        pts, single = validation.points(x, self.dim)
        r = self._rotation(pts)
        return r[0] if single else r

    def speed_scaling(self, x: np.ndarray) -> np.ndarray:
        """``1 + kappa(x) = exp(kappa'(x))``, positive, ``1`` away from the data: ``(N,)``."""
        pts, single = validation.points(x, self.dim)
        s = np.exp(self._log_speed(pts))
        return s[0] if single else s

    def modulation(self, x: np.ndarray) -> np.ndarray:
        """``M(x) = (1 + kappa(x)) R(theta(x))``: ``(N, d, d)``, or ``(d, d)`` for one point."""
        pts, single = validation.points(x, self.dim)
        M = np.exp(self._log_speed(pts))[:, None, None] * rotation_matrices(self._rotation(pts), self.dim)
        return M[0] if single else M

    def _modulate(self, pts: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.exp(self._log_speed(pts))[:, None] * rotate(self._rotation(pts), v)

    def modulated_velocity(self, x: np.ndarray) -> np.ndarray:
        """The LMDS field ``M(x) f(x)`` with the base at its initial state."""
        pts, single = validation.points(x, self.dim)
        v = self._modulate(pts, self._f(pts))
        return v[0] if single else v

    # -- the motion-generator protocol: the state is the base's ---------------------------------
    @property
    def off_time(self) -> float:
        return float(self.base.off_time)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        pts, _ = validation.points(x0, self.dim, "x0")
        return np.asarray(self.base.initial_state(pts), dtype=float)

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """``M(x)`` times the base's velocity of each instance in its own state."""
        pts, single = validation.points(x, self.dim)
        st = np.atleast_2d(np.asarray(state, dtype=float))
        if st.ndim != 2 or st.shape[0] != pts.shape[0]:
            raise ValueError(f"state must have one row per point ({pts.shape[0]}), got shape {st.shape}")
        v = self._modulate(pts, np.asarray(self.base.velocity(pts, st), dtype=float))
        return v[0] if single else v

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(self.base.advance(state, dt, x), dtype=float)

    def phase(self, state: np.ndarray) -> np.ndarray:
        """The base's phase (``1`` for a DS base)."""
        return np.asarray(self.base.phase(state), dtype=float)

    # -- learning -------------------------------------------------------------------------------
    def _demo_targets(
        self, demo: Any, X_ref: np.ndarray | None, R_ref: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """One demonstration's usable points: ``X``, ``xdot``, ``f(X)``, rotation and log-speed
        targets, and how many points were skipped (``|f(x_d)| ~ 0``)."""
        pos, vel = demo_arrays(demo, self.dim)
        fx = self._f(pos)
        nf = np.linalg.norm(fx, axis=1)
        nv = np.linalg.norm(vel, axis=1)
        scale = max(float(nf.max()), float(nv.max()))
        keep = nf > _SKIP_RTOL * scale
        pos, vel, fx, nf, nv = pos[keep], vel[keep], fx[keep], nf[keep], nv[keep]
        rot = rotation_targets(fx, vel)
        if self.dim == 2 and pos.shape[0] > 0:
            rot = _unwrap_demo(rot, pos, X_ref, R_ref)
        lo, hi = self.speed_ratio_bounds
        log_speed = np.log(np.clip(nv / np.where(nf > 0, nf, 1.0), lo, hi))
        return pos, vel, fx, rot, log_speed, int(np.count_nonzero(~keep))

    def training_data(self, demos: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inputs ``x_d``, rotation targets ``(n, 1 | 3)`` and log-speed targets ``(n,)`` of ``demos``
        (skipped points left out, 2-D angles unwrapped and on a common branch)."""
        X, R, S, _ = self._training_data(demos)
        return X, R, S

    def _training_data(self, demos: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        xs: list[np.ndarray] = []
        rs: list[np.ndarray] = []
        ss: list[np.ndarray] = []
        skipped = 0
        for demo in as_demos(demos):
            X_ref = np.concatenate(xs) if xs else None
            R_ref = np.concatenate(rs) if rs else None
            pos, _, _, rot, log_speed, n_skip = self._demo_targets(demo, X_ref, R_ref)
            xs.append(pos)
            rs.append(rot)
            ss.append(log_speed)
            skipped += n_skip
        return np.concatenate(xs), np.concatenate(rs), np.concatenate(ss), skipped

    def _check_demo_dims(self, demo_list: list) -> None:
        for demo in demo_list:
            pos = getattr(demo, "pos", None)
            shape: tuple[int, ...] = () if pos is None else np.shape(pos)
            if len(shape) != 2:
                raise TypeError(f"a demonstration needs a (T, d) 'pos' array, got {type(demo).__name__}")
            check_dim(int(shape[1]))

    def fit(self, demos: Any) -> LMDS:
        """Learn ``theta`` and ``kappa'`` from every usable point of ``demos`` (no sparsity), replacing
        any previous data; with ``fit_base`` the base system is fitted on ``demos`` first.

        Atomic: if anything fails, the model is left as it was.
        """
        demo_list = as_demos(demos)
        self._check_demo_dims(demo_list)
        old_base = self._fit_base_on(demo_list) if self.fit_base else None
        try:
            X, R, S, skipped = self._training_data(demo_list)
            if X.shape[0] == 0:
                raise ValueError("no usable training point: the base velocity f(x_d) vanishes at every point")
            rot_gp = self._fit_gp(X, R, np.pi**2)
            speed_gp = self._fit_gp(
                X,
                S[:, None],
                float(np.log(max(self.speed_ratio_bounds[1], 1 / self.speed_ratio_bounds[0])) ** 2),
            )
        except BaseException:
            if old_base is not None:
                self._restore_base(old_base)
            raise
        self.rotation_gp_, self.speed_gp_ = rot_gp, speed_gp
        self.n_kept_, self.n_offered_ = X.shape[0], X.shape[0] + skipped
        self.n_skipped_ = skipped
        return self

    def partial_fit(self, demos: Any) -> LMDS:
        """Add demonstration points one by one, keeping a point only if the current modulated
        velocity misses it: ``|xdot_d - M(x_d) f(x_d)| > c_bar`` (hyper-parameters stay fixed).

        Atomic: if adding a point fails, the points added by this call are removed again. A learner
        with ``fit_base`` whose base is not fitted yet fits it on this call's demonstrations first;
        afterwards the base is never refitted (only the modulation learns incrementally).
        """
        demo_list = as_demos(demos)
        self._check_demo_dims(demo_list)
        if self._base is None:
            # fit_base and not fitted yet: the base learns from this call's demonstrations, once.
            self._fit_base_on(demo_list)
        old = (self.rotation_gp_, self.speed_gp_)
        n_before = self.n_train
        rot_gp = old[0] if old[0] is not None else self._new_gp()
        speed_gp = old[1] if old[1] is not None else self._new_gp()
        kept = offered = skipped = 0

        def offers() -> Iterator[Offer]:
            # The targets of a demonstration depend on the rotations kept so far (read per demonstration).
            nonlocal offered, skipped
            for demo in demo_list:
                fitted = old[0] is not None or kept > 0
                X_ref = np.asarray(rot_gp.X_train_) if fitted else None
                R_ref = np.asarray(rot_gp.Y_train_).reshape(n_before + kept, -1) if fitted else None
                pos, vel, fx, rot, log_speed, n_skip = self._demo_targets(demo, X_ref, R_ref)
                skipped += n_skip
                offered += pos.shape[0] + n_skip
                for x, v, f, r, s in zip(pos, vel, fx, rot, log_speed, strict=True):
                    yield Offer(x, v, (f, r, s))

        def predict(offer: Offer) -> np.ndarray:
            x, f = offer.x[None, :], offer.target[0]
            r_hat = np.asarray(rot_gp.predict(x), dtype=float).reshape(1, -1)
            s_hat = float(np.asarray(speed_gp.predict(x)).reshape(-1)[0])
            return np.exp(s_hat) * rotate(r_hat, f[None, :])[0]

        def add(offer: Offer) -> None:
            nonlocal kept
            _, r, s = offer.target
            rot_gp.add(offer.x, r)
            speed_gp.add(offer.x, np.array([s]))
            kept += 1

        def rollback() -> None:
            for gp in old:
                truncate(gp, n_before)

        sparse_update(
            offers(),
            c_bar=self.c_bar,
            predict=predict,
            add=add,
            rollback=rollback,
            empty=old[0] is None,
            prior=lambda offer: offer.target[0],  # no modulation yet: the base velocity f
        )
        fitted = old[0] is not None or kept > 0
        if fitted:
            self.rotation_gp_, self.speed_gp_ = rot_gp, speed_gp
        self.n_kept_, self.n_offered_, self.n_skipped_ = kept, offered, skipped
        return self

    # -- persistence ----------------------------------------------------------------------------
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        base_cfg, arrays = persistence.pack(self.base_ds, "base")
        fitted = self.rotation_gp_ is not None and self.speed_gp_ is not None
        config: dict[str, Any] = {
            "params": self._params_state(),
            "base": base_cfg,
            "base_fitted": self._base is not None,
            "rotation_hyperparameters": self.rotation_gp_.get_params() if fitted else None,  # type: ignore[union-attr]
            "speed_hyperparameters": self.speed_gp_.get_params() if fitted else None,  # type: ignore[union-attr]
            "n_kept": self.n_kept_,
            "n_offered": self.n_offered_,
            "n_skipped": self.n_skipped_,
        }
        if fitted:
            assert self.rotation_gp_ is not None and self.speed_gp_ is not None
            X = np.asarray(self.rotation_gp_.X_train_, dtype=float)
            arrays["X"] = X
            arrays["rotation_targets"] = np.asarray(self.rotation_gp_.Y_train_, dtype=float).reshape(
                X.shape[0], -1
            )
            arrays["log_speed_targets"] = np.asarray(self.speed_gp_.Y_train_, dtype=float).reshape(
                X.shape[0], 1
            )
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> LMDS:
        base = persistence.unpack(config["base"], arrays, "base")
        model = cls(base, **cls._params_from_state(config["params"]))
        if model.fit_base and config["base_fitted"]:
            model._load_fitted_base(base)
            check_dim(model.dim)
        if config["rotation_hyperparameters"] is not None:
            X = arrays["X"]
            model.rotation_gp_ = GaussianProcess(**config["rotation_hyperparameters"]).fit(
                X, arrays["rotation_targets"]
            )
            model.speed_gp_ = GaussianProcess(**config["speed_hyperparameters"]).fit(
                X, arrays["log_speed_targets"]
            )
        model.n_kept_ = validation.non_negative_int("n_kept", config["n_kept"])
        model.n_offered_ = validation.non_negative_int("n_offered", config["n_offered"])
        model.n_skipped_ = validation.non_negative_int("n_skipped", config["n_skipped"])
        return model

    def __repr__(self) -> str:
        return f"LMDS(base_ds={self.base_ds!r}, c_bar={self.c_bar}, n_train={self.n_train})"
