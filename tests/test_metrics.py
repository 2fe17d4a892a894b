import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rds_gym import metrics


def test_parallel_segments_area_is_h_times_L():
    L, h = 7.0, 0.5
    s = np.linspace(0, L, 13)
    a = np.c_[s, np.zeros_like(s)]
    b = np.c_[s, np.full_like(s, h)]
    assert metrics.swept_error_area(a, b) == pytest.approx(h * L)
    assert metrics.swept_error_area(a, b, resample="time") == pytest.approx(h * L)
    assert metrics.swept_error_area(a, b, resample=None) == pytest.approx(h * L)


def test_identical_paths_give_zero():
    rng = np.random.default_rng(0)
    p = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    assert metrics.swept_error_area(p, p, resample=None) == 0.0
    assert metrics.dtw_distance(p, p) == 0.0


def test_n_dimensional_area_is_rotation_invariant():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    area_2d = metrics.segment_areas(a, b)
    q, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    lift = lambda p: np.c_[p, np.zeros((len(p), 3))] @ q.T  # noqa: E731
    np.testing.assert_allclose(metrics.segment_areas(lift(a), lift(b)), area_2d, rtol=1e-9, atol=1e-12)


def test_convex_tetragon_matches_shoelace():
    rng = np.random.default_rng(2)
    for _ in range(50):
        # a convex quadrilateral: points on a circle in angular order
        ang = np.sort(rng.uniform(0, 2 * np.pi, 4))
        pts = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.5, 3)
        xe = pts[[0, 1]]
        xd = pts[[3, 2]]  # tetragon (xe0, xe1, xd1, xd0) = (p0, p1, p2, p3)
        x, y = pts[:, 0], pts[:, 1]
        shoelace = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        assert metrics.segment_areas(xe, xd)[0] == pytest.approx(shoelace)


def test_path_resampling_is_equidistant_and_time_is_not():
    # the same straight path, sampled densely at its start and sparsely at its end
    s = np.linspace(0, 1, 30) ** 3
    p = np.c_[s, 2 * s]
    r = metrics.resample_path(p, 11)
    np.testing.assert_allclose(np.linalg.norm(np.diff(r, axis=0), axis=1), np.sqrt(5) / 10)
    rt = metrics.resample_time(p, 11)
    assert np.ptp(np.linalg.norm(np.diff(rt, axis=0), axis=1)) > 0.1


def test_sea_resampling_choice_matters_for_timing_but_not_for_path():
    # the reproduction traces the demonstration's path at a different pace
    s = np.linspace(0, 1, 100)
    demo = np.c_[np.cos(3 * s), np.sin(3 * s)]
    slow = s**2
    rep = np.c_[np.cos(3 * slow), np.sin(3 * slow)]
    assert metrics.swept_error_area(rep, demo, resample="path") < 1e-3
    assert metrics.swept_error_area(rep, demo, resample="time") > 10 * metrics.swept_error_area(rep, demo)


def test_velocity_rmse():
    v = np.ones((10, 2))
    assert metrics.velocity_rmse(v, v) == 0.0
    assert metrics.velocity_rmse(v + np.array([3.0, 4.0]), v) == pytest.approx(5.0)


def test_dtw_against_bruteforce():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(7, 2)), rng.normal(size=(9, 2))
    c = np.linalg.norm(a[:, None] - b[None], axis=2)
    D = np.full((8, 10), np.inf)
    D[0, 0] = 0
    for i in range(1, 8):
        for j in range(1, 10):
            D[i, j] = c[i - 1, j - 1] + min(D[i - 1, j], D[i, j - 1], D[i - 1, j - 1])
    assert metrics.dtw_distance(a, b) == pytest.approx(D[-1, -1])


def test_convergence_time_and_distance():
    t = np.linspace(0, 1, 11)
    x = np.c_[np.exp(-5 * t), np.zeros_like(t)]
    tc = metrics.convergence_time(t, x, np.zeros(2), tol=0.1)
    assert tc == pytest.approx(t[np.argmax(np.exp(-5 * t) <= 0.1)])
    assert metrics.convergence_time(t, x + 1, np.zeros(2), tol=0.1) == np.inf


def test_stall_intervals():
    t = np.linspace(0, 3, 301)
    x = np.where(t[:, None] < 2, 0.6, 0.6 * np.exp(-3 * (t[:, None] - 2))) * np.ones((1, 2))
    v = np.gradient(x, t, axis=0)
    stalls = metrics.stall_intervals(t, x, v, np.zeros(2), speed_tol=1e-3, distance_tol=0.05)
    assert len(stalls) == 1
    assert stalls[0][0] == 0.0 and 1.9 <= stalls[0][1] <= 2.0
    np.testing.assert_allclose(stalls[0][2], [0.6, 0.6])


def test_bad_inputs():
    good = np.zeros((5, 2))
    with pytest.raises(ValueError, match="NaN"):
        metrics.swept_error_area(np.full((5, 2), np.nan), good)
    with pytest.raises(ValueError, match="dimension mismatch"):
        metrics.swept_error_area(np.zeros((5, 3)), good)
    with pytest.raises(ValueError, match="resample"):
        metrics.swept_error_area(good, good, resample="space")
    with pytest.raises(ValueError, match="equal shapes"):
        metrics.swept_error_area(np.zeros((4, 2)), good, resample=None)
    with pytest.raises(ValueError, match="empty"):
        metrics.summary([])


@settings(max_examples=50, deadline=None)
@given(st.integers(2, 40), st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_area_properties(n, d, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    areas = metrics.segment_areas(a, b)
    assert areas.shape == (n - 1,) and np.all(areas >= 0)
    # translation invariance and quadratic scaling
    shift = rng.normal(size=d)
    np.testing.assert_allclose(metrics.segment_areas(a + shift, b + shift), areas, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(metrics.segment_areas(2 * a, 2 * b), 4 * areas, rtol=1e-9, atol=1e-12)
