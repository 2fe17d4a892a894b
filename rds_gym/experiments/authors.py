"""The authors' own SEDS models of the 26 LASA shapes, read from the user's copy of their repository.

Saveriano & Lee's MATLAB code (public repository ``matteosaveriano/RDS``, 2024) ships one SEDS model
per LASA shape in ``Lib/Data/LASA_hand_writing_dataset/SEDS_models/Model_<n>.mat``: ``Priors``
``(K, 1)``, ``Mu`` ``(4, K)``, ``Sigma`` ``(4, 4, K)`` (a GMM over ``[x; xdot]``, mm and mm/s) and the
data it was trained on, ``xDemo`` / ``xdDemo`` ``(2, 303)``: the first 3 demonstrations sub-sampled
``1:10:1000`` plus their last point. ``<n>`` counts in the order of their ``load_LASA_models.m``
(:data:`MODEL_ORDER`), not in rds-gym's alphabetical :data:`rds_gym.data.lasa.SINGLE_NAMES`.

rds-gym does not redistribute these files: set ``RDS_GYM_AUTHORS_DIR`` to a clone of the repository
(or to its ``SEDS_models`` directory). Files are read with :func:`scipy.io.loadmat` (data only, no
code runs) and validated; a bad file raises :class:`AuthorsModelError`.

A model becomes a :class:`~rds_gym.ds.seds.SEDS` through :meth:`SEDS.from_gmm` where it has SEDS's
form (every component's equilibrium at the goal, ``b_k = -A_k x*``, and ``A_k + A_k^T`` negative
definite). Where it has not — Zshape: one component has ``b_k != 0`` — :func:`authors_ds` falls back
to plain Gaussian mixture regression of the same GMM (:class:`GMRDS`, what their ``GMR.m``
computes), which has no global-stability guarantee; :func:`authors_ds` says which it returned.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.io import loadmat  # type: ignore[import-untyped]

from rds_gym import validation
from rds_gym.data.demonstration import Demonstration
from rds_gym.ds.seds import SEDS

__all__ = [
    "ENV_VAR",
    "MODEL_ORDER",
    "SUBDIR",
    "AuthorsModel",
    "AuthorsModelError",
    "GMRDS",
    "authors_dir",
    "available",
    "model_path",
    "load_model",
    "authors_ds",
]

ENV_VAR = "RDS_GYM_AUTHORS_DIR"
SUBDIR = Path("Lib/Data/LASA_hand_writing_dataset/SEDS_models")
"""Where the models sit inside a clone of ``matteosaveriano/RDS``."""

MODEL_ORDER: tuple[str, ...] = (
    "Angle", "BendedLine", "CShape", "GShape", "heee", "JShape", "Khamesh", "LShape", "NShape",
    "PShape", "RShape", "Saeghe", "Sharpc", "Sine", "Snake", "Spoon", "Sshape", "Trapezoid", "Worm",
    "WShape", "Zshape", "JShape_2", "Leaf_1", "Leaf_2", "DoubleBendedLine", "Line",
)  # fmt: skip
"""``Model_<n>.mat`` holds shape ``MODEL_ORDER[n - 1]`` (the order of the authors' ``load_LASA_models.m``;
checked against the LASA data by ``tests/test_authors.py`` when a copy is available)."""


class AuthorsModelError(ValueError):
    """An authors' model file is missing, unreadable, or not a GMM of the documented layout."""


def authors_dir() -> Path:
    """The directory holding ``Model_<n>.mat``: ``$RDS_GYM_AUTHORS_DIR`` or its ``SEDS_models`` sub-directory.

    Raises :class:`FileNotFoundError` naming the variable when it is unset or points nowhere usable.
    """
    raw = os.environ.get(ENV_VAR)
    if not raw:
        raise FileNotFoundError(
            f"the authors' SEDS models are not bundled with rds-gym: set {ENV_VAR} to a clone of "
            "https://github.com/matteosaveriano/RDS (or to its SEDS_models directory)"
        )
    root = Path(raw)
    for cand in (root, root / SUBDIR):
        if (cand / "Model_1.mat").is_file():
            return cand
    raise FileNotFoundError(f"{ENV_VAR}={raw!r}: no Model_1.mat there nor in {SUBDIR} below it")


def available() -> bool:
    """Whether :func:`authors_dir` finds the models (for optional table rows and tests)."""
    try:
        authors_dir()
    except FileNotFoundError:
        return False
    return True


def model_path(shape: str, directory: Path | None = None) -> Path:
    """The file of ``shape``'s model (``Model_<n>.mat``, ``n`` from :data:`MODEL_ORDER`)."""
    validation.choice("shape", shape, list(MODEL_ORDER))
    base = authors_dir() if directory is None else Path(directory)
    return base / f"Model_{MODEL_ORDER.index(shape) + 1}.mat"


@dataclass(frozen=True)
class AuthorsModel:
    """One authors' model in rds-gym's row layout.

    Attributes
    ----------
    shape : the LASA shape.
    priors : ``(K,)``; means : ``(K, 2d)``; covariances : ``(K, 2d, 2d)`` — the GMM over ``[x; xdot]``.
    train_pos, train_vel : ``(N, d)`` the data the model was trained on (``xDemo``, ``xdDemo``).
    """

    shape: str
    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    train_pos: np.ndarray
    train_vel: np.ndarray

    @property
    def n_components(self) -> int:
        return int(self.priors.size)

    @property
    def dim(self) -> int:
        return int(self.means.shape[1] // 2)

    def training_demos(self, n_demos: int = 3) -> list[Demonstration]:
        """The training data split back into ``n_demos`` equal demonstrations (time stamps unknown:
        unit-spaced placeholders; use positions and velocities only)."""
        n_demos = validation.positive_int("n_demos", n_demos)
        n = self.train_pos.shape[0]
        if n % n_demos:
            raise AuthorsModelError(f"{n} training points do not split into {n_demos} demonstrations")
        m = n // n_demos
        return [
            Demonstration(self.train_pos[s : s + m], self.train_vel[s : s + m], np.arange(m))
            for s in range(0, n, m)
        ]


def _array(mat: dict, key: str, path: Path) -> np.ndarray:
    if key not in mat:
        names = sorted(k for k in mat if not k.startswith("__"))
        raise AuthorsModelError(f"{path}: no variable {key!r} (has {names})")
    arr = np.asarray(mat[key])
    if arr.dtype.kind not in "fiu":
        raise AuthorsModelError(f"{path}: {key} is not numeric (dtype {arr.dtype})")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise AuthorsModelError(f"{path}: {key} has non-finite entries")
    return arr


def read_model(path: Path, shape: str = "") -> AuthorsModel:
    """Read and validate one ``Model_<n>.mat`` file (the layout in the module docs)."""
    path = Path(path)
    if not path.is_file():
        raise AuthorsModelError(f"authors' model file {path} is missing")
    try:
        mat = loadmat(path)
    except Exception as exc:  # scipy raises several types on bad files
        raise AuthorsModelError(f"{path} is not a readable .mat file: {exc}") from exc
    priors = _array(mat, "Priors", path).reshape(-1)
    Mu = _array(mat, "Mu", path)
    Sigma = _array(mat, "Sigma", path)
    K = priors.size
    if Sigma.ndim == 2 and K == 1:  # MATLAB drops a trailing singleton dimension
        Sigma = Sigma[:, :, None]
    if Mu.ndim != 2 or Mu.shape[1] != K or Mu.shape[0] % 2 or Mu.shape[0] == 0:
        raise AuthorsModelError(f"{path}: Mu must be (2d, K) with K = {K} priors, got {Mu.shape}")
    D = Mu.shape[0]
    if Sigma.shape != (D, D, K):
        raise AuthorsModelError(f"{path}: Sigma must be ({D}, {D}, {K}), got {Sigma.shape}")
    if np.any(priors <= 0):
        raise AuthorsModelError(f"{path}: priors must be positive, got {priors.tolist()}")
    pos = _array(mat, "xDemo", path)
    vel = _array(mat, "xdDemo", path)
    d = D // 2
    if pos.ndim != 2 or pos.shape[0] != d or vel.shape != pos.shape:
        raise AuthorsModelError(
            f"{path}: xDemo and xdDemo must both be ({d}, N), got {pos.shape}, {vel.shape}"
        )
    return AuthorsModel(
        shape=shape,
        priors=priors / priors.sum(),
        means=Mu.T.copy(),
        covariances=np.moveaxis(Sigma, 2, 0).copy(),
        train_pos=pos.T.copy(),
        train_vel=vel.T.copy(),
    )


@lru_cache(maxsize=32)
def _load_cached(shape: str, directory: str) -> AuthorsModel:
    return read_model(model_path(shape, Path(directory)), shape)


def load_model(shape: str) -> AuthorsModel:
    """The authors' model of ``shape`` from :func:`authors_dir` (cached per directory)."""
    return _load_cached(validation.choice("shape", shape, list(MODEL_ORDER)), str(authors_dir()))


class GMRDS:
    """Gaussian mixture regression of a GMM over ``[x; xdot]`` as a DS.

    ``xdot = sum_k h_k(x) (mu_k^xdot + Sigma_k^{xdot x} (Sigma_k^x)^{-1} (x - mu_k^x))``.

    What the authors' ``GMR.m`` evaluates; unlike :class:`~rds_gym.ds.seds.SEDS` it does not require
    the components to share the equilibrium, so it carries no stability guarantee (used only where
    ``SEDS.from_gmm`` refuses a model). ``goal`` is where the demonstrations end.
    """

    def __init__(self, priors: np.ndarray, means: np.ndarray, covariances: np.ndarray, goal: np.ndarray):
        self.priors = validation.finite_array("priors", priors, ndim=1)
        self.means = validation.finite_array("means", means, ndim=2)
        self.covariances = validation.finite_array("covariances", covariances, ndim=3)
        K, D = self.means.shape
        if self.priors.size != K or D % 2 or self.covariances.shape != (K, D, D):
            raise ValueError(
                f"GMR needs priors (K,), means (K, 2d), covariances (K, 2d, 2d); got "
                f"{self.priors.shape}, {self.means.shape}, {self.covariances.shape}"
            )
        d = D // 2
        self._goal = validation.vector("goal", goal, d)
        Sx = self.covariances[:, :d, :d]
        try:
            chol = np.linalg.cholesky(Sx)
        except np.linalg.LinAlgError as exc:
            raise ValueError("a position covariance of the GMM is not positive definite") from exc
        self._A = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(self.covariances[:, d:, :d], 1, 2)), 1, 2)
        self._Cinv = np.linalg.inv(chol)
        self._log_norm = np.log(self.priors / self.priors.sum()) - np.sum(
            np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1
        )

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    @property
    def dim(self) -> int:
        return int(self._goal.size)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``(N, d)`` velocities for ``(N, d)`` positions; ``(d,)`` for ``(d,)``."""
        pts, single = validation.points(x, self.dim)
        d = self.dim
        e = pts[:, None, :] - self.means[None, :, :d]
        sol = np.einsum("kij,nkj->nki", self._Cinv, e)
        ell = self._log_norm - 0.5 * np.sum(sol * sol, axis=2)
        ell -= ell.max(axis=1, keepdims=True)
        h = np.exp(ell)
        h /= h.sum(axis=1, keepdims=True)
        y = self.means[None, :, d:] + np.einsum("kij,nkj->nki", self._A, e)
        f = np.einsum("nk,nki->ni", h, y)
        return f[0] if single else f


def authors_ds(shape: str, goal: np.ndarray | None = None) -> tuple[SEDS | GMRDS, str]:
    """The authors' model of ``shape`` as a DS, and ``"seds"`` or ``"gmr"`` saying which form it has.

    ``SEDS.from_gmm`` (stability checked, equilibrium at ``goal``, default the origin); where it
    refuses the model, the GMM's plain regression :class:`GMRDS` (no stability guarantee).
    """
    model = load_model(shape)
    g = np.zeros(model.dim) if goal is None else validation.vector("goal", goal, model.dim)
    try:
        return SEDS.from_gmm(model.priors, model.means, model.covariances, goal=g), "seds"
    except ValueError:
        return GMRDS(model.priors, model.means, model.covariances, g), "gmr"
