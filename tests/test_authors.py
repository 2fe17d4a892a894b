"""The authors' SEDS-model loader (rds_gym.experiments.authors) on small files in the authors' layout.

Files are written with scipy.io.savemat in the layout of ``Model_<n>.mat`` (Priors (K, 1), Mu (2d, K),
Sigma (2d, 2d, K), xDemo / xdDemo (d, N)); the oracle for the regression is an independent Gaussian
mixture regression built on scipy.stats. When ``RDS_GYM_AUTHORS_DIR`` points to a copy of the
authors' repository, the shape order is also checked against the LASA data.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat
from scipy.stats import multivariate_normal

from rds_gym.ds.seds import SEDS
from rds_gym.experiments import accuracy, accuracy_report, authors, table_i


def _gmm(b_offset: float = 0.0):
    """A 2-component GMM over [x; xdot] whose regression is A_k x (+ b on component 1)."""
    A = np.array([[[-2.0, 0.5], [-0.5, -1.0]], [[-1.0, 0.0], [0.3, -3.0]]])
    mu_x = np.array([[10.0, 5.0], [2.0, -1.0]])
    Sx = np.array([[[4.0, 1.0], [1.0, 3.0]], [[2.0, -0.5], [-0.5, 1.5]]])
    Q = np.array([np.eye(2) * 0.5, np.eye(2) * 0.2])
    means, covs = [], []
    for k in range(2):
        mu_v = A[k] @ mu_x[k] + (np.array([b_offset, 0.0]) if k == 1 else 0.0)
        Svx = A[k] @ Sx[k]
        cov = np.block([[Sx[k], Svx.T], [Svx, Svx @ np.linalg.solve(Sx[k], Svx.T) + Q[k]]])
        means.append(np.r_[mu_x[k], mu_v])
        covs.append(cov)
    return np.array([0.4, 0.6]), np.array(means), np.array(covs)


def _write(path: Path, priors, means, covs, n: int = 6, **extra) -> Path:
    rng = np.random.default_rng(0)
    data = {
        "Priors": priors.reshape(-1, 1),
        "Mu": means.T,
        "Sigma": np.moveaxis(covs, 0, 2),
        "xDemo": rng.normal(size=(2, n)),
        "xdDemo": rng.normal(size=(2, n)),
        "K": np.uint8(priors.size),
    }
    data.update(extra)
    savemat(path, data)
    return path


def _gmr_oracle(priors, means, covs, x):
    parts = zip(priors, means, covs, strict=True)
    h = np.array([p * multivariate_normal(m[:2], c[:2, :2]).pdf(x) for p, m, c in parts])
    h /= h.sum()
    ys = [m[2:] + c[2:, :2] @ np.linalg.solve(c[:2, :2], x - m[:2]) for m, c in zip(means, covs, strict=True)]
    return sum(hk * y for hk, y in zip(h, ys, strict=True))


@pytest.fixture
def model_dir(tmp_path, monkeypatch):
    d = tmp_path / "RDS" / authors.SUBDIR
    d.mkdir(parents=True)
    monkeypatch.setenv(authors.ENV_VAR, str(tmp_path / "RDS"))
    authors._load_cached.cache_clear()
    yield d
    authors._load_cached.cache_clear()


def test_reads_the_layout_and_builds_seds(model_dir):
    priors, means, covs = _gmm()
    _write(model_dir / "Model_1.mat", priors, means, covs)  # Model_1 is Angle in the authors' order
    assert authors.MODEL_ORDER[0] == "Angle" and authors.model_path("Angle").name == "Model_1.mat"
    m = authors.load_model("Angle")
    assert m.n_components == 2 and m.dim == 2 and m.train_pos.shape == (6, 2)
    np.testing.assert_allclose(m.means, means)
    np.testing.assert_allclose(m.covariances, covs)
    ds, kind = authors.authors_ds("Angle")
    assert kind == "seds" and isinstance(ds, SEDS)
    for x in ([3.0, -2.0], [12.0, 4.0], [0.5, 0.5]):
        np.testing.assert_allclose(ds(np.array(x)), _gmr_oracle(priors, means, covs, np.array(x)), rtol=1e-9)
    np.testing.assert_allclose(ds(np.zeros(2)), 0.0, atol=1e-12)  # the goal is the equilibrium
    # the repository root and the SEDS_models directory itself are both accepted
    assert authors.authors_dir() == model_dir


def test_gmr_fallback_where_seds_refuses(model_dir, monkeypatch):
    priors, means, covs = _gmm(b_offset=4.0)  # component 1 has no equilibrium at the goal
    _write(model_dir / "Model_21.mat", priors, means, covs)
    monkeypatch.setenv(authors.ENV_VAR, str(model_dir))
    _write(model_dir / "Model_1.mat", *_gmm())
    with pytest.raises(ValueError, match="no equilibrium"):
        SEDS.from_gmm(priors, means, covs, goal=np.zeros(2))
    ds, kind = authors.authors_ds("Zshape")
    assert kind == "gmr" and isinstance(ds, authors.GMRDS)
    pts = np.array([[3.0, -2.0], [12.0, 4.0], [-5.0, 1.0]])
    want = np.array([_gmr_oracle(priors, means, covs, x) for x in pts])
    np.testing.assert_allclose(ds(pts), want, rtol=1e-9)
    np.testing.assert_allclose(ds(pts[0]), want[0], rtol=1e-9)


def test_bad_files_raise_named_errors(model_dir, tmp_path, monkeypatch):
    priors, means, covs = _gmm()
    with pytest.raises(authors.AuthorsModelError, match="missing"):
        authors.read_model(model_dir / "Model_9.mat")
    _write(model_dir / "Model_2.mat", priors, means, covs[:, :3, :3])
    with pytest.raises(authors.AuthorsModelError, match="Sigma"):
        authors.read_model(model_dir / "Model_2.mat")
    (model_dir / "Model_3.mat").write_bytes(b"not a mat file")
    with pytest.raises(authors.AuthorsModelError, match="readable"):
        authors.read_model(model_dir / "Model_3.mat")
    _write(model_dir / "Model_4.mat", -priors, means, covs)
    with pytest.raises(authors.AuthorsModelError, match="priors"):
        authors.read_model(model_dir / "Model_4.mat")
    with pytest.raises(ValueError, match="shape"):
        authors.model_path("NoSuchShape", model_dir)
    monkeypatch.delenv(authors.ENV_VAR)
    assert not authors.available()
    with pytest.raises(FileNotFoundError, match=authors.ENV_VAR):
        authors.authors_dir()
    monkeypatch.setenv(authors.ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="Model_1.mat"):
        authors.authors_dir()


def test_authors_rows_are_listed_not_run_without_the_models(monkeypatch):
    monkeypatch.delenv(authors.ENV_VAR, raising=False)
    row = table_i.row_spec("SEDS (authors' models)")
    assert row.base == "authors" and not accuracy.row_available(row)
    text = accuracy_report.summary_markdown([], (), (row.name,), accuracy.protocol_text(), 0.0)
    assert "SEDS (authors' models) | needs RDS_GYM_AUTHORS_DIR" in text


@pytest.mark.skipif(not authors.available(), reason="needs RDS_GYM_AUTHORS_DIR (the authors' repository)")
def test_real_models_match_the_lasa_shapes():
    from rds_gym.data import lasa

    idx = list(range(0, 1000, 10)) + [999]  # their 1:10:1000 plus the last point
    kinds = {}
    for shape in authors.MODEL_ORDER:
        m = authors.load_model(shape)
        ref = np.concatenate([d.pos[idx] for d in lasa.load(shape).demos[:3]])
        np.testing.assert_allclose(m.train_pos, ref, atol=1e-9)
        kinds[shape] = authors.authors_ds(shape)[1]
    assert [s for s, k in kinds.items() if k == "gmr"] == ["Zshape"]
