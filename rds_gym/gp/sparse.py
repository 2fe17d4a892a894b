"""The sparse, all-or-nothing ``partial_fit`` loop of the GP-based learners (paper Eq. cost).

RDS, LMDS and GP-DS grow their Gaussian processes point by point with one rule: an offered point
``(x, y)`` is kept only if the model's current prediction misses it, ``|y - y_hat(x)| > c_bar``,
where ``y_hat`` is predicted from the points kept so far (hyper-parameters fixed). If keeping a point
fails (or computing an offer or a prediction does), every point this call added is removed again
and the error propagates: the model is left as it was. :func:`sparse_update` is that loop once; each
learner supplies what it predicts, what it stores and how it rolls back (:func:`truncate` for a GP).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import numpy as np

from rds_gym import validation
from rds_gym.gp.process import GaussianProcess

__all__ = ["Offer", "sparse_update", "truncate"]


class Offer(NamedTuple):
    """One point offered to :func:`sparse_update`."""

    x: np.ndarray
    """Where (the GP input)."""
    y: np.ndarray
    """What the model should predict at ``x``: compared with the prediction."""
    target: Any = None
    """What ``add`` stores (a GP target, or a learner's tuple of them); ``None``: ``y``."""


def sparse_update(
    offers: Iterable[Offer],
    *,
    c_bar: float,
    predict: Callable[[Offer], np.ndarray] | None,
    add: Callable[[Offer], object],
    rollback: Callable[[], None],
    empty: bool,
    prior: Callable[[Offer], np.ndarray] | None = None,
    first_point: str = "threshold",
) -> int:
    """Offer the points one by one, keep those the model misses by more than ``c_bar``; the number kept.

    ``predict(offer)``: the prediction at ``offer.x`` from the points kept so far (called only once
    the model has a point); ``None``: no test, every offer is kept. ``prior(offer)``: the prediction
    of the model without points (default zero, the GP's prior mean). ``empty``: whether the model has
    no points before this call. ``first_point``: ``"threshold"`` tests the first point of an empty
    model against ``prior`` like any other; ``"always"`` keeps it whatever its target.
    ``add(offer)`` keeps a point. ``offers`` may be a generator that reads the model as it grows: it
    is consumed inside the guarded loop. On any exception ``rollback()`` undoes this call's additions
    and the exception propagates.
    """
    validation.choice("first_point", first_point, ["threshold", "always"])
    kept = 0
    try:
        for offer in offers:
            if predict is None or (empty and first_point == "always"):
                keep = True
            else:
                if empty:
                    y_hat = np.zeros_like(offer.y) if prior is None else prior(offer)
                else:
                    y_hat = predict(offer)
                keep = bool(np.linalg.norm(offer.y - y_hat) > c_bar)
            if keep:
                add(offer)
                empty = False
                kept += 1
    except BaseException:
        rollback()
        raise
    return kept


def truncate(gp: GaussianProcess | None, n: int) -> None:
    """Undo the points a failed update added: refit ``gp`` on its first ``n`` points (``None``: nothing)."""
    if gp is not None and gp.n_train_ != n:
        gp.fit(np.array(gp.X_train_[:n]), np.array(np.asarray(gp.Y_train_)[:n]))
