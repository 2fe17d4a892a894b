"""The paper's Eq. (seds2_rds) learned incrementally: ``f_orig + u_CLF + s u_RDS`` (Sec. V-B, case 3) --
the initial CLF-DM (:class:`~rds_gym.ds.clfdm.CLFDM`), then RDS learned on later demonstrations."""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.gpds import PAPER_GP
from rds_gym.generators.rds import RDS
from rds_gym.gp import NotFittedError

__all__ = ["CLFDMRDS", "PAPER_RDS"]

PAPER_RDS: dict[str, Any] = {**PAPER_GP, "t_f": 10.0}
"""RDS's settings in the paper's multi-model experiment (Table II's GP, ``t_f`` 10 s)."""


_RDS_KEYS = (
    "signal_variance",
    "squared_length_scale",
    "noise_variance",
    "c_bar",
    "alpha",
    "t_f",
    "s0",
)


@persistence.register("CLFDMRDS")
class CLFDMRDS:
    """The paper's Eq. (seds2_rds) learned incrementally: ``f_orig + u_CLF + s u_RDS`` (case 3).

    ``fit(demos)`` learns the base :class:`CLFDM` (GP and CLF) on ``demos`` and starts an empty RDS;
    ``partial_fit(demo)`` on a fitted model teaches RDS only (Eq. cost sparsity, fixed
    hyper-parameters), the GP and the CLF stay as they were; on an unfitted model it is ``fit``.
    Fitted, it is a :class:`~rds_gym.generators.base.MotionGenerator` (the RDS clock is its state).

    Parameters
    ----------
    base_params : keyword arguments of :class:`CLFDM`.
    rds_params : keyword arguments of :class:`~rds_gym.generators.rds.RDS` among ``signal_variance``,
        ``squared_length_scale``, ``noise_variance``, ``c_bar``, ``alpha``, ``t_f``, ``s0``
        (default: the paper's Table II GP, ``t_f`` 10 s, RDS's own ``c_bar = 0``, i.e. every point;
        the paper's ``c_bar = 0.01 m/s`` is 10 in LASA's mm/s).
    """

    def __init__(self, base_params: dict | None = None, rds_params: dict | None = None) -> None:
        self.base_params = validation.options_mapping("base_params", base_params, tuple(CLFDM().get_params()))
        rds: dict[str, Any] = dict(PAPER_RDS)
        rds.update(validation.options_mapping("rds_params", rds_params, _RDS_KEYS))
        self.rds_params = rds
        CLFDM(**self.base_params)  # validate now, not at fit time
        RDS(_Placeholder(), **self.rds_params)
        self.rds_: RDS | None = None

    @classmethod
    def on_base(cls, base: CLFDM, rds_params: dict | None = None) -> CLFDMRDS:
        """A fitted model on an already fitted ``base`` (used as is, not copied), RDS without data."""
        if not isinstance(base, CLFDM):
            raise TypeError(f"base must be a CLFDM, got {type(base).__name__}")
        base._fitted()
        params = base.get_params()
        if params["goal"] is None:
            params.pop("goal")
        model = cls(params, rds_params)
        model.rds_ = RDS(base, **model.rds_params)
        return model

    def _fitted(self) -> RDS:
        if self.rds_ is None:
            raise NotFittedError("CLFDMRDS is not fitted yet; call fit(demonstrations) first")
        return self.rds_

    @property
    def base_(self) -> CLFDM:
        base = self._fitted().base_ds
        assert isinstance(base, CLFDM)
        return base

    @property
    def n_kept_(self) -> int:
        return self._fitted().n_kept_

    @property
    def n_offered_(self) -> int:
        return self._fitted().n_offered_

    def fit(self, demos: Any) -> CLFDMRDS:
        """Learn the base CLF-DM on ``demos``; RDS starts without data."""
        base = CLFDM(**self.base_params).fit(demos)
        self.rds_ = RDS(base, **self.rds_params)
        return self

    def partial_fit(self, demos: Any, first_point: str = "threshold") -> CLFDMRDS:
        """Teach RDS the points of ``demos`` (sparsity rule; ``first_point``: see
        :meth:`RDS.partial_fit <rds_gym.generators.rds.RDS.partial_fit>`); ``fit`` on an unfitted model."""
        if self.rds_ is None:
            return self.fit(demos)
        self.rds_.partial_fit(demos, first_point=first_point)
        return self

    # the motion-generator protocol, delegated to the RDS
    @property
    def goal(self) -> np.ndarray:
        return self._fitted().goal

    @property
    def dim(self) -> int:
        return self._fitted().dim

    @property
    def off_time(self) -> float:
        return self._fitted().off_time

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        return self._fitted().initial_state(x0)

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        return self._fitted().velocity(x, state)

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        return self._fitted().advance(state, dt, x)

    def phase(self, state: np.ndarray) -> np.ndarray:
        return self._fitted().phase(state)

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        base = dict(self.base_params)
        arrays: dict[str, np.ndarray] = {}
        if base.get("goal") is not None:
            arrays["goal"] = np.asarray(base.pop("goal"), dtype=float)
        else:
            base.pop("goal", None)
        config: dict[str, Any] = {"base_params": base, "rds_params": dict(self.rds_params), "rds": None}
        if self.rds_ is not None:
            config["rds"], rds_arrays = persistence.pack(self.rds_, "rds")
            arrays.update(rds_arrays)
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> CLFDMRDS:
        base = dict(config["base_params"])
        if "goal" in arrays:
            base["goal"] = arrays["goal"]
        model = cls(base, config["rds_params"])
        if config["rds"] is not None:
            model.rds_ = persistence.unpack(config["rds"], arrays, "rds")
        return model

    def __repr__(self) -> str:
        return f"CLFDMRDS({'unfitted' if self.rds_ is None else repr(self.rds_)})"


class _Placeholder:
    """A 1-D stable DS used only to validate RDS settings before the base is learned."""

    goal = np.zeros(1)
    dim = 1

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return -np.asarray(x, dtype=float)
