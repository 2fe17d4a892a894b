"""Exact Gaussian-process regression for the RDS reshaping input (Saveriano & Lee 2018, Sec. III).

A small package, one concern per module:

* :mod:`rds_gym.gp.kernel` -- the paper's squared-exponential kernel (Eq. ``se_rbf``) as an object
  holding its hyper-parameters (``signal_variance``, ``squared_length_scale`` = the paper's ``l``,
  ``noise_variance``), their optimiser bounds and the gradient w.r.t. their logarithms;
* :mod:`rds_gym.gp.cholesky` -- the growing Cholesky factor: preallocated buffers, rank-one append,
  jitter policy;
* :mod:`rds_gym.gp.likelihood` -- the log marginal likelihood, its gradient and the ML-II optimiser
  as functions;
* :mod:`rds_gym.gp.hyperparameters` -- ML-II hyper-parameter fitting: its limits, start points and
  warnings;
* :mod:`rds_gym.gp.data` -- the training data's checks;
* :mod:`rds_gym.gp.process` -- :class:`GaussianProcess`, a thin scikit-learn-style model with
  ``fit``, ``add``, ``predict``, ``log_marginal_likelihood`` and ``optimize_hyperparameters``;
* :mod:`rds_gym.gp.sparse` -- the sparse, all-or-nothing ``partial_fit`` loop of the GP learners.

``squared_length_scale`` is a *squared* length (units of ``x^2``); ``SquaredExponential.length`` is
its square root, scikit-learn's ``RBF(length_scale=...)``.
"""

from rds_gym.gp.cholesky import GrowingCholesky
from rds_gym.gp.hyperparameters import (
    MAX_OPTIMIZE_POINTS,
    WARN_OPTIMIZE_POINTS,
    HyperparameterBoundWarning,
    SlowOptimizationWarning,
)
from rds_gym.gp.kernel import DEFAULT_BOUNDS, HYPERPARAMETER_NAMES, SquaredExponential, squared_exponential
from rds_gym.gp.likelihood import OptimizationProgress, log_marginal_likelihood
from rds_gym.gp.process import GaussianProcess, NotFittedError

__all__ = [
    "DEFAULT_BOUNDS",
    "GaussianProcess",
    "GrowingCholesky",
    "HYPERPARAMETER_NAMES",
    "HyperparameterBoundWarning",
    "MAX_OPTIMIZE_POINTS",
    "NotFittedError",
    "OptimizationProgress",
    "SlowOptimizationWarning",
    "SquaredExponential",
    "WARN_OPTIMIZE_POINTS",
    "log_marginal_likelihood",
    "squared_exponential",
]
