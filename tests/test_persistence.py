"""Loading a model file: nothing blocks, nothing unbounded is computed, every bad file gets a named error.

The forged files here are what an attacker can write: the SHA-256 in the header is no signature, so
each carries a valid checksum and stays inside the size limits.
"""

import json
import os
import time
import tracemalloc

import numpy as np
import pytest
from test_validation import returns_within

from rds_gym import persistence
from rds_gym.data import Demonstration
from rds_gym.ds import LinearDS
from rds_gym.generators.rds import RDS
from rds_gym.validation import FileFormatError, NotRegularFileError, ResourceLimitError

GP = {"signal_variance": 1.0, "squared_length_scale": 0.05, "noise_variance": 1e-3}


def arc_demo(n=30, offset=0.0):
    t = np.linspace(0, 1.5, n)
    pos = np.c_[np.cos(2 * t) - 1.2, np.sin(2 * t) + offset]
    return Demonstration(pos=pos, vel=np.gradient(pos, t, axis=0), t=t)


def write_model_file(path, model_cfg, arrays, **header_fields):
    """A model file as an attacker writes it: any header, a checksum that matches, compressed arrays."""
    header = {
        "format": persistence.FORMAT,
        "version": persistence.FORMAT_VERSION,
        "model": model_cfg,
        "metadata": {},
        "shapes": {k: [list(a.shape), a.dtype.str] for k, a in arrays.items()},
    }
    header.update(header_fields)
    header["sha256"] = persistence._digest(header, arrays)
    blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez_compressed(path, __header__=blob, **arrays)
    return path


def forged_rds(path, n_points, nest=1):
    """An RDS (``nest`` of them stacked) whose GP claims ``n_points`` distinct training points each."""
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo(5))
    for _ in range(nest - 1):
        model = RDS(model, **GP).fit(arc_demo(5, 0.1))
    cfg, arrays = persistence.pack(model)
    rng = np.random.default_rng(0)
    for key in list(arrays):
        if key.endswith("X") or key.endswith("Y"):
            arrays[key] = rng.uniform(-1.0, 1.0, size=(n_points, 2))
    return write_model_file(path, cfg, arrays)


def test_forged_20000_point_gp_is_refused_before_it_is_factorised(tmp_path):
    # Before: 2 KB on disk, 3.2 GB RSS while loading. Now refused by max_train_points, allocating ~nothing.
    path = forged_rds(tmp_path / "forged.npz", 20_000)
    assert path.stat().st_size < 1_000_000  # random points compress less than zeros; still small
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(ResourceLimitError, match=r"20000 GP training points.*max_train_points=5000") as info:
        RDS.load(path)
    elapsed = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert info.value.limit_name == "max_train_points" and info.value.limit == persistence.MAX_TRAIN_POINTS
    assert "pass a larger max_train_points" in str(info.value)
    assert peak < 20e6, f"the refused load allocated {peak / 1e6:.0f} MB"  # a 20000^2 factor is 3.2 GB
    assert elapsed < 5.0


def test_the_limit_counts_every_gp_in_the_file_and_can_be_raised(tmp_path):
    one = forged_rds(tmp_path / "one.npz", 300)
    stacked = forged_rds(tmp_path / "stacked.npz", 300, nest=2)
    assert RDS.load(one, max_train_points=300).n_train == 300
    with pytest.raises(ResourceLimitError, match="max_train_points=299"):
        RDS.load(one, max_train_points=299)
    with pytest.raises(ResourceLimitError, match=r"600 GP training points .*max_train_points=500"):
        RDS.load(stacked, max_train_points=500)  # 300 + 300: no single GP is above the limit
    back = RDS.load(stacked, max_train_points=600)
    assert back.n_train == 300 and back.base.n_train == 300
    # Outside a load the limit does not exist: fitting more points than it is fine.
    assert RDS(LinearDS(3.0, dim=2), **GP).fit([arc_demo(40), arc_demo(40, 0.2)]).n_train == 80
    persistence.charge_train_points(10**9)  # no load in progress: a no-op


def test_a_project_model_loads_under_the_default_limits(tmp_path):
    model = RDS(LinearDS(3.0, dim=2), **GP).fit([arc_demo(100), arc_demo(100, 0.1), arc_demo(90, 0.2)])
    back = RDS.load(model.save(tmp_path / "m.npz"))
    x = np.random.default_rng(1).normal(size=(5, 2))
    np.testing.assert_allclose(back.reshaping_input(x), model.reshaping_input(x), rtol=1e-9, atol=1e-12)


def test_nesting_is_bounded(tmp_path):
    model = LinearDS(3.0, dim=2)
    for _ in range(40):  # RDS on RDS on ... 40 deep, each unfitted: nothing to factorise
        model = RDS(model, **GP)
    path = persistence.save(model, tmp_path / "deep.npz")
    with pytest.raises(ResourceLimitError, match=r"nest deeper than max_depth=32") as info:
        persistence.load(path)
    assert info.value.limit_name == "max_depth"
    assert isinstance(persistence.load(path, max_depth=41), RDS)
    # A header nested beyond what JSON can parse is an unreadable file, not a RecursionError.
    header = '{"format": "rds-gym/model", "x": ' + "[" * 200_000 + "]" * 200_000 + "}"
    blob = np.frombuffer(header.encode(), dtype=np.uint8)
    np.savez(tmp_path / "deeper.npz", __header__=blob)
    with pytest.raises(FileFormatError, match="unreadable header"):
        persistence.load(tmp_path / "deeper.npz")


def test_loading_a_fifo_or_device_never_blocks(tmp_path):
    fifo = tmp_path / "agent.npz"
    os.mkfifo(fifo)
    for fn in (persistence.load, persistence.read_header, RDS.load):
        with pytest.raises(NotRegularFileError, match=r".*agent.npz is not a regular file \(a FIFO"):
            returns_within(5, fn, fifo)
    with pytest.raises(NotRegularFileError, match="character device"):
        persistence.load("/dev/zero")  # would otherwise read forever
    with pytest.raises(NotRegularFileError, match="directory"):
        persistence.load(tmp_path)
    with pytest.raises(FileNotFoundError, match="no model file at"):
        persistence.load(tmp_path / "missing.npz")


@pytest.mark.parametrize(
    "shapes",
    [
        "abc",
        ["X"],
        {"base/A": "abc", "base/goal": [[2], "<f8"]},
        {"base/A": [["2", 2], "<f8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[2.0, 2], "<f8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[-2, 2], "<f8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[True, 2], "<f8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[2, 2], 8], "base/goal": [[2], "<f8"]},
        {"base/A": [[2, 2]], "base/goal": [[2], "<f8"]},
        {"base/A": [[3, 2], "<f8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[2, 2], "<i8"], "base/goal": [[2], "<f8"]},
        {"base/A": [[2, 2], "<f8"]},
    ],
)
def test_tampered_shapes_are_a_file_format_error(tmp_path, shapes):
    cfg, arrays = persistence.pack(RDS(LinearDS(3.0, dim=2), **GP))
    path = write_model_file(tmp_path / "t.npz", cfg, arrays, shapes=shapes)
    with pytest.raises(FileFormatError, match="not a valid rds-gym model file"):
        persistence.load(path)


def test_version_mismatch_says_what_differs(tmp_path):
    cfg, arrays = persistence.pack(LinearDS(3.0, dim=2))
    for version, shown in (("2", r"'2' \(str\)"), (1, r"1 \(int\)"), (2.0, r"2.0 \(float\)"), (None, "None")):
        path = write_model_file(tmp_path / "v.npz", cfg, arrays, version=version)
        with pytest.raises(FileFormatError, match=f"format version {shown}.*reads version 2 \\(int\\) only"):
            persistence.load(path)


@pytest.mark.parametrize(
    "edit, says",
    [
        (lambda c: c["config"].pop("params"), "KeyError: 'params'"),
        (lambda c: c["config"].update(params=[1, 2]), "TypeError"),
        (lambda c: c["config"]["params"].update(t_f=-1.0), "t_f must be a positive number"),
        (lambda c: c["config"]["params"].update(relative_length_bounds=5), "TypeError"),
        (lambda c: c.update(type=["RDS"]), r"unknown model type \['RDS'\]"),
        (lambda c: c.update(type="NoSuchModel"), "unknown model type 'NoSuchModel'"),
        (lambda c: c.update(arrays="base/A"), "'arrays' must be a list of names"),
        (lambda c: c["config"].update(n_kept=1e400), "n_kept must be an integer, got inf"),
        (lambda c: c["config"].update(base=[]), "expected a dict with 'type' and 'config'"),
        (lambda c: c["config"].update(fitted_hyperparameters={"signal_variance": 1.0}), "KeyError: 'X'"),
    ],
)
def test_malformed_fields_are_named_errors_naming_the_file(tmp_path, edit, says):
    cfg, arrays = persistence.pack(RDS(LinearDS(3.0, dim=2), **GP))
    edit(cfg)
    path = write_model_file(tmp_path / "m.npz", cfg, arrays)
    with pytest.raises(FileFormatError, match=f"m.npz is not a valid rds-gym model file: .*{says}"):
        persistence.load(path)
