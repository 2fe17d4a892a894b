import numpy as np
import pytest

from rds_gym.data import Demonstration, lasa, synthetic


def test_names_are_the_30_lasa_motions():
    assert len(lasa.NAMES) == 30
    assert len(lasa.SINGLE_NAMES) == 26
    assert lasa.NAMES[-4:] == tuple(f"Multi_Models_{i}" for i in range(1, 5))
    files = {p.stem for p in lasa.data_dir().glob("*.mat")}
    assert files == set(lasa.NAMES)


def test_load_shapes_and_units():
    m = lasa.load("GShape")
    assert len(m) == 7
    for d in m:
        assert d.pos.shape == (1000, 2) and d.vel.shape == (1000, 2) and d.t.shape == (1000,)
        np.testing.assert_allclose(d.pos[-1], 0.0, atol=1e-9)  # every LASA demo ends at the origin
        assert 10 < np.ptp(d.pos, axis=0).max() < 60  # millimetres
    # the stored velocities are the time derivative of the stored positions
    d = m[0]
    fd = np.gradient(d.pos, d.t, axis=0)
    assert np.median(np.abs(fd - d.vel)) < 0.05 * np.median(np.abs(d.vel))


def test_unknown_name_lists_valid_names():
    with pytest.raises(ValueError, match="unknown LASA shape 'Gshape'.*GShape"):
        lasa.load("Gshape")


def test_env_var_override(tmp_path, monkeypatch):
    import shutil

    shutil.copy(lasa.data_dir() / "Angle.mat", tmp_path / "Angle.mat")
    monkeypatch.setenv(lasa.ENV_VAR, str(tmp_path))
    assert lasa.data_dir() == tmp_path
    assert lasa.load("Angle")[0].pos.shape == (1000, 2)
    with pytest.raises(FileNotFoundError):
        lasa.load("GShape")
    monkeypatch.setenv(lasa.ENV_VAR, str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="not a directory"):
        lasa.data_dir()


def test_corrupted_mat_file(tmp_path, monkeypatch):
    (tmp_path / "Angle.mat").write_bytes(b"not a mat file")
    monkeypatch.setenv(lasa.ENV_VAR, str(tmp_path))
    with pytest.raises(ValueError, match="not a readable LASA"):
        lasa.load("Angle")


def test_subsample_and_drop_last():
    d = lasa.load("Sine")[0]
    s = d.subsample(100)
    assert s.n_samples == 100
    np.testing.assert_array_equal(s.pos[0], d.pos[0])
    np.testing.assert_array_equal(s.pos[-1], d.pos[-1])
    assert abs(s.dt - 10 * d.dt * 999 / 990) < 1e-9 * d.dt or abs(s.dt / d.dt - 999 / 99) < 1e-9
    t = s.drop_last(10)
    assert t.n_samples == 90
    np.testing.assert_array_equal(t.pos, s.pos[:90])
    with pytest.raises(ValueError):
        d.subsample(0)
    with pytest.raises(ValueError):
        s.drop_last(100)


def test_demonstration_validation():
    with pytest.raises(ValueError, match="NaN"):
        Demonstration(np.array([[0.0, np.nan]]), np.zeros((1, 2)), [0.0])
    with pytest.raises(ValueError, match="empty"):
        Demonstration(np.zeros((0, 2)), np.zeros((0, 2)), [])
    with pytest.raises(ValueError, match="does not match"):
        Demonstration(np.zeros((3, 2)), np.zeros((3, 3)), [0, 1, 2])
    with pytest.raises(ValueError, match="increasing"):
        Demonstration(np.zeros((3, 2)), np.zeros((3, 2)), [0, 0, 1])
    with pytest.raises(ValueError, match="dt"):
        Demonstration.from_positions(np.zeros((3, 2)), dt=0.0)


def test_highdim_demonstration_matches_paper_protocol():
    d = synthetic.highdim_demonstration()
    assert d.pos.shape == (100, 6)
    assert d.t[0] == 0.25 and d.t[-1] == 1.25
    start, goal = np.deg2rad(synthetic.HIGHDIM_START_DEG), np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    # starts on the original motion xdot = 3(goal - x) at t = 0.25 s ...
    np.testing.assert_allclose(d.pos[0], goal + (start - goal) * np.exp(-0.75))
    # ... and ends 20 deg further on every joint
    np.testing.assert_allclose(np.rad2deg(d.pos[-1] - d.pos[0]), 20.0)
    np.testing.assert_allclose(np.gradient(d.pos, d.t, axis=0), d.vel, atol=1e-9)


def test_spurious_demonstration():
    d = synthetic.spurious_demonstration()
    np.testing.assert_allclose(d.pos[0], [0, 0])
    np.testing.assert_allclose(d.pos[-1], [0.6, 0.6])


# -- what a loaded demonstration lets a caller do ---------------------------------------------------
def test_lasa_arrays_cannot_be_made_writeable_again():
    demo = lasa.load("Angle")[0]
    for arr in (demo.pos, demo.vel, demo.t, demo.pos[:10], demo.pos.T, demo.pos.view()):
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="WRITEABLE"):
            arr.setflags(write=True)
        with pytest.raises(ValueError, match="read-only"):
            arr[...] = 0.0
    assert np.abs(lasa.load("Angle")[0].pos).max() > 1.0  # the cache is untouched
    derived = [
        demo.subsample(100),
        demo.drop_last(5),
        demo.scaled(2.0),
        Demonstration.from_positions(demo.pos, 0.01),
    ]
    for d in derived:
        with pytest.raises(ValueError, match="WRITEABLE"):
            d.pos.setflags(write=True)


def test_a_pickled_demonstration_stays_checked_and_frozen():
    import pickle

    demo = lasa.load("Angle")[1]
    back = pickle.loads(pickle.dumps(demo))
    np.testing.assert_array_equal(back.pos, demo.pos)
    np.testing.assert_array_equal(back.t, demo.t)
    with pytest.raises(ValueError, match="WRITEABLE"):
        back.vel.setflags(write=True)


def test_a_fifo_in_the_lasa_directory_is_refused_not_waited_on(tmp_path, monkeypatch):
    import os

    from test_validation import returns_within

    from rds_gym.validation import NotRegularFileError

    os.mkfifo(tmp_path / "Angle.mat")
    monkeypatch.setenv(lasa.ENV_VAR, str(tmp_path))
    with pytest.raises(NotRegularFileError, match=r"LASA file .*Angle.mat is not a regular file \(a FIFO"):
        returns_within(5, lasa.load, "Angle")
    with pytest.raises(FileNotFoundError, match="no LASA file at"):
        lasa.load("GShape")
    (tmp_path / "Sine.mat").write_bytes(b"not a mat file")
    with pytest.raises(ValueError, match="not a readable LASA .mat file"):
        lasa.load("Sine")
