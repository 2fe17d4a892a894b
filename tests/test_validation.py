"""The one home of input checks: named errors, files that are not regular, bounded reads, environment."""

import json
import os
import threading

import pytest

from rds_gym import validation
from rds_gym.experiments import parallel
from rds_gym.validation import (
    EnvironmentVariableError,
    FileFormatError,
    NotRegularFileError,
    ResourceLimitError,
)


def returns_within(seconds, fn, *args, **kwargs):
    """Run ``fn`` in a thread; fail (instead of hanging the suite) if it does not return in time."""
    out: dict = {}

    def run():
        try:
            out["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - handed back to the test
            out["error"] = exc

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"{fn.__name__} blocked for more than {seconds} s"
    if "error" in out:
        raise out["error"]
    return out["value"]


def test_error_types_are_value_errors_and_named():
    assert issubclass(ResourceLimitError, ValueError)
    assert issubclass(FileFormatError, ValueError)
    assert issubclass(NotRegularFileError, ValueError) and issubclass(NotRegularFileError, OSError)
    assert issubclass(EnvironmentVariableError, ValueError)
    err = ResourceLimitError("too many", limit_name="max_rows", value=5, limit=3)
    assert (err.limit_name, err.value, err.limit, str(err)) == ("max_rows", 5, 3, "too many")


def test_positive_int_maximum_is_a_resource_limit():
    assert validation.positive_int("max_steps", 10, maximum=10) == 10
    with pytest.raises(ResourceLimitError, match=r"max_steps=1000000000000 is above its limit 1000") as info:
        validation.positive_int("max_steps", 10**12, maximum=1000)
    assert info.value.limit_name == "max_steps"


def test_a_fifo_is_refused_before_it_is_opened(tmp_path):
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    with pytest.raises(NotRegularFileError, match=r"pipe.npz is not a regular file \(a FIFO"):
        returns_within(5, validation.check_regular_file, fifo, "model file")
    with pytest.raises(NotRegularFileError, match="FIFO"):
        returns_within(5, validation.open_regular_file, fifo, "model file")
    with pytest.raises(NotRegularFileError, match="FIFO"):
        returns_within(5, validation.read_json_file, fifo, "run record")
    with pytest.raises(NotRegularFileError, match="FIFO"):
        validation.check_replaceable(fifo, "episodes.csv")


def test_devices_directories_and_missing_files(tmp_path):
    for path, kind in (("/dev/null", "character device"), (tmp_path, "directory")):
        with pytest.raises(NotRegularFileError, match=kind):
            validation.check_regular_file(path)
        with pytest.raises(NotRegularFileError, match=kind):
            returns_within(5, validation.open_regular_file, path)
        with pytest.raises(NotRegularFileError, match=kind):
            validation.check_replaceable(path)
    with pytest.raises(FileNotFoundError, match="no agent file at"):
        validation.check_regular_file(tmp_path / "missing", "agent file")
    with pytest.raises(FileNotFoundError, match="no agent file at"):
        validation.open_regular_file(tmp_path / "missing", "agent file")
    assert validation.check_replaceable(tmp_path / "new.csv") == tmp_path / "new.csv"
    with pytest.raises(FileNotFoundError, match="does not exist"):
        validation.check_replaceable(tmp_path / "nodir" / "new.csv")


def test_symlinks_are_followed_to_what_they_name(tmp_path):
    (tmp_path / "real.json").write_text('{"a": 1}')
    (tmp_path / "link.json").symlink_to(tmp_path / "real.json")
    assert validation.read_json_file(tmp_path / "link.json") == {"a": 1}
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "to_fifo").symlink_to(tmp_path / "fifo")
    with pytest.raises(NotRegularFileError):
        returns_within(5, validation.read_json_file, tmp_path / "to_fifo")


def test_open_regular_file_reads_blocking_and_bounded(tmp_path):
    path = tmp_path / "data.bin"
    path.write_bytes(b"x" * 1000)
    with validation.open_regular_file(path) as fh:
        assert os.get_blocking(fh.fileno())
        assert fh.read() == b"x" * 1000
    with pytest.raises(ResourceLimitError, match="max_bytes=999") as info:
        validation.open_regular_file(path, "record", max_bytes=999)
    assert (info.value.value, info.value.limit) == (1000, 999)
    assert validation.read_regular_file(path, max_bytes=1000) == b"x" * 1000
    with pytest.raises(ResourceLimitError):
        validation.read_regular_file(path, max_bytes=10)


def test_read_json_file_names_the_file_on_bad_content(tmp_path):
    cases = {
        "trunc.json": b'{"a": [1, 2',
        "binary.json": b"\xff\xfe\x00",
        "nan.json": b'{"x": NaN}',
        "deep.json": b"[" * 100_000 + b"]" * 100_000,
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(FileFormatError, match=f"run record .*{name} is not valid JSON"):
            validation.read_json_file(tmp_path / name, "run record")
    (tmp_path / "ok.json").write_text(json.dumps({"episodes": [1, 2]}))
    assert validation.read_json_file(tmp_path / "ok.json") == {"episodes": [1, 2]}


def test_env_int_names_the_variable(monkeypatch):
    monkeypatch.delenv("RDS_GYM_TEST_N", raising=False)
    assert validation.env_int("RDS_GYM_TEST_N", default=3) == 3
    monkeypatch.setenv("RDS_GYM_TEST_N", " 4 ")
    assert validation.env_int("RDS_GYM_TEST_N", default=3) == 4
    monkeypatch.setenv("RDS_GYM_TEST_N", "")
    assert validation.env_int("RDS_GYM_TEST_N", default=3) == 3
    for bad in ("abc", "2.5", "0", "-1", "+-3", "--3", "1e3", "٣", "0x10", "9" * 40):
        monkeypatch.setenv("RDS_GYM_TEST_N", bad)
        with pytest.raises(EnvironmentVariableError, match=r"RDS_GYM_TEST_N=.* must be an integer >= 1"):
            validation.env_int("RDS_GYM_TEST_N", default=3)
    monkeypatch.setenv("RDS_GYM_TEST_N", "65")
    with pytest.raises(EnvironmentVariableError, match="<= 64"):
        validation.env_int("RDS_GYM_TEST_N", default=3, maximum=64)


def test_rds_gym_workers_is_read_through_the_named_check(monkeypatch):
    monkeypatch.setenv("RDS_GYM_WORKERS", "abc")
    with pytest.raises(EnvironmentVariableError, match="RDS_GYM_WORKERS='abc' must be an integer >= 1"):
        parallel.default_workers()
    monkeypatch.setenv("RDS_GYM_WORKERS", "3")
    assert parallel.default_workers() == 3
    monkeypatch.delenv("RDS_GYM_WORKERS")
    assert parallel.default_workers() == max(1, min(2, os.cpu_count() or 1))


def test_wall_time_names_the_workers_the_run_used(monkeypatch):
    assert parallel.wall_time(528.6, 2) == "wall time 529 s with 2 worker process(es)"
    monkeypatch.setenv("RDS_GYM_WORKERS", "3")
    assert parallel.wall_time(0.4, None) == "wall time 0 s with 3 worker process(es)"
