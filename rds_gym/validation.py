"""The one home of input checks: every public entry point validates through these functions.

Each raises ``ValueError`` (or ``TypeError`` for a wrong kind of object) with a message that names
the offending argument and what was expected, so a user never sees a raw numpy or float() error.

The project's named error types live here too, so that every layer can raise and catch them without
importing upward. Each subclasses ``ValueError`` (the command line reports it in one line, exit 2):

* :class:`ResourceLimitError` -- an input asks for more than a documented limit allows (array rows or
  bytes in a file, integration steps, GP training points to factorise); the message names the limit's
  parameter and how to raise it.
* :class:`FileFormatError` -- a file is corrupted, tampered with, truncated, of another kind or version.
* :class:`NotRegularFileError` -- a path to read or to replace is a FIFO, a device, a socket or a
  directory (also an ``OSError``). Reading such a path could block forever or never end, so the
  checks below refuse it *before* anything reads from it.
* :class:`EnvironmentVariableError` -- an ``RDS_GYM_*`` environment variable holds an unusable value.

Files: :func:`check_regular_file` (a path to read), :func:`check_replaceable` (a path to write over),
:func:`open_regular_file` (open for reading without ever blocking on a FIFO, with an optional size
limit), :func:`read_regular_file` and :func:`read_json_file` (bounded reads). Environment:
:func:`env_int`. What a file expands to (archives, YAML) and the allocations its numbers ask for:
:mod:`rds_gym.limits`.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "ResourceLimitError",
    "FileFormatError",
    "UnsafeFileError",
    "NotRegularFileError",
    "SymlinkError",
    "EnvironmentVariableError",
    "UsageError",
    "check_regular_file",
    "check_replaceable",
    "check_not_symlink",
    "open_regular_file",
    "read_regular_file",
    "read_json_file",
    "MAX_JSON_BYTES",
    "env_int",
    "real",
    "positive",
    "non_negative",
    "positive_int",
    "non_negative_int",
    "in_range",
    "points",
    "finite_array",
    "vector",
    "options_mapping",
    "choice",
    "short_repr",
]


MAX_JSON_BYTES = 16 * 1024 * 1024
"""Default size limit of :func:`read_json_file` (16 MiB: the project's largest JSON record is ~100 KB)."""


class ResourceLimitError(ValueError):
    """An input asks for more than a documented limit allows.

    Attributes
    ----------
    limit_name : the parameter that sets the limit (pass a larger value of it to go beyond).
    value : what the input asked for.
    limit : the limit in force.
    """

    def __init__(self, message: str, *, limit_name: str, value: Any, limit: Any) -> None:
        super().__init__(message)
        self.limit_name = limit_name
        self.value = value
        self.limit = limit


class FileFormatError(ValueError):
    """A file is not what it should be: corrupted, tampered with, truncated, another kind or version."""


class UnsafeFileError(FileFormatError):
    """A file names something that using it would import or run: a ``module:attr`` string, a class, an
    environment id rds-gym does not register (gymnasium imports the module of an id ``"mod:Name"``).
    Refused whatever the caller trusts: rds-gym never lets a file choose what gets imported."""


class NotRegularFileError(ValueError, OSError):
    """A path to read or to replace exists but is not a regular file (FIFO, device, socket, directory)."""


class SymlinkError(NotRegularFileError):
    """A path to write is a symbolic link: rds-gym never writes through a link it did not create
    (the write would replace the link's target, wherever it points)."""


def check_not_symlink(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` unless it is a symbolic link (:class:`SymlinkError` naming the link and its target).
    Only the last component is looked at: a linked directory holding the file is fine."""
    if os.path.islink(path):
        try:
            dest = os.readlink(os.fspath(path))
        except OSError:
            dest = "?"
        raise SymlinkError(
            f"refusing to write {what} {os.fspath(path)}: it is a symbolic link (to {short_repr(dest)}), "
            "and writing it would replace the link's target; remove the link or write to another path"
        )
    return Path(path)


class EnvironmentVariableError(ValueError):
    """An environment variable the project reads holds a value it cannot use."""


class UsageError(ValueError):
    """A command-line argument that cannot be honoured."""


def real(name: str, value: Any) -> float:
    """``value`` as a finite float; strings, ``None``, bools and NaN/inf are refused by name."""
    if isinstance(value, bool) or isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a real number, got {short_repr(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {short_repr(value)}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {short_repr(value)}")
    return v


def positive(name: str, value: Any) -> float:
    """A finite float ``> 0``."""
    v = real(name, value)
    if not v > 0:
        raise ValueError(f"{name} must be a positive number (> 0), got {short_repr(value)}")
    return v


def non_negative(name: str, value: Any) -> float:
    """A finite float ``>= 0``."""
    v = real(name, value)
    if not v >= 0:
        raise ValueError(f"{name} must be a number >= 0, got {short_repr(value)}")
    return v


def in_range(name: str, value: Any, low: float, high: float) -> float:
    """A finite float in the closed interval ``[low, high]``."""
    v = real(name, value)
    if not low <= v <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {short_repr(value)}")
    return v


def _integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, float, np.floating)):
        raise TypeError(f"{name} must be an integer, got {short_repr(value)}")
    if isinstance(value, (float, np.floating)) and not (math.isfinite(value) and float(value).is_integer()):
        raise TypeError(f"{name} must be an integer, got {short_repr(value)}")
    return int(value)


def positive_int(name: str, value: Any, minimum: int = 1, maximum: int | None = None) -> int:
    """An integer ``>= minimum`` (default 1); ``2.0`` is accepted, ``2.5``, ``True`` and ``'2'`` are not.

    With ``maximum``, a larger value raises :class:`ResourceLimitError` (use it for sizes that become
    allocations or loops: step counts, sub-steps, sample counts).
    """
    v = _integer(name, value)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {short_repr(value)}")
    if maximum is not None and v > maximum:
        raise ResourceLimitError(
            f"{name}={v} is above its limit {maximum}", limit_name=name, value=v, limit=maximum
        )
    return v


def non_negative_int(name: str, value: Any) -> int:
    """An integer ``>= 0``."""
    return positive_int(name, value, minimum=0)


def finite_array(name: str, value: Any, ndim: int | None = None) -> np.ndarray:
    """A float array with only finite entries (optionally of ``ndim`` dimensions)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def vector(name: str, value: Any, dim: int) -> np.ndarray:
    """A finite float ``(dim,)`` vector."""
    arr = finite_array(name, value)
    if arr.shape != (dim,):
        raise ValueError(f"{name} must have shape ({dim},), got {arr.shape}")
    return arr


def points(value: Any, dim: int, name: str = "x") -> tuple[np.ndarray, bool]:
    """``value`` as a finite float ``(N, dim)`` array, and whether a single ``(dim,)`` point was given."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}) or ({dim},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr, single


def options_mapping(name: str, value: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    """``None`` or a mapping whose keys are all in ``allowed`` (unknown keys are refused, not ignored)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a dict or None, got {type(value).__name__}")
    unknown = sorted(set(map(str, value)) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {name} {unknown}; allowed: {list(allowed)}")
    return dict(value)


def choice(name: str, value: Any, allowed: tuple[str, ...] | list[str]) -> str:
    """A string among ``allowed``; the error lists them."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"unknown {name} {short_repr(value)}; choose one of {list(allowed)}")
    return value


# -- files -----------------------------------------------------------------------------------------
def _kind(mode: int) -> str:
    for test, kind in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return kind
    return "not a regular file"


def _not_regular(what: str, path: Any, mode: int) -> NotRegularFileError:
    return NotRegularFileError(
        f"{what} {os.fspath(path)} is not a regular file ({_kind(mode)}); refusing to use it"
    )


def check_regular_file(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` (symlinks followed) if it is an existing regular file.

    Raises ``FileNotFoundError`` if nothing is there and :class:`NotRegularFileError` for a FIFO, a
    device, a socket or a directory, without opening it (opening a FIFO blocks until a writer comes).
    ``what`` names the file in the message (``"model file"``, ``"agent directory's config.json"``).
    Use it before handing a path to a library that opens it itself; to read the file yourself use
    :func:`open_regular_file`, which also closes the gap between the check and the open.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"no {what} at {os.fspath(path)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise _not_regular(what, path, st.st_mode)
    return Path(path)


def check_replaceable(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` if writing it can only create or replace a regular file (nothing there, or a regular
    file, symlinks followed); a FIFO, device, socket or directory raises :class:`NotRegularFileError`
    (opening a FIFO to write blocks until a reader comes; a device would be written to). The directory
    must exist (``FileNotFoundError`` otherwise).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        parent = Path(os.path.realpath(path)).parent
        if not parent.is_dir():
            raise FileNotFoundError(
                f"cannot write {what} {os.fspath(path)}: directory {parent} does not exist"
            ) from None
        return Path(path)
    if not stat.S_ISREG(st.st_mode):
        raise NotRegularFileError(
            f"refusing to replace {what} {os.fspath(path)}: it exists and is not a regular file "
            f"({_kind(st.st_mode)})"
        )
    return Path(path)


def open_regular_file(path: str | os.PathLike, what: str = "file", max_bytes: int | None = None) -> IO[bytes]:
    """Open ``path`` for binary reading, refusing anything but a regular file, never blocking.

    The file is opened with ``O_NONBLOCK`` (a FIFO then opens at once instead of waiting for a
    writer), checked with ``fstat`` on the open descriptor (no race between check and use), and
    refused with :class:`NotRegularFileError` unless regular. With ``max_bytes``, a larger file raises
    :class:`ResourceLimitError`. Returns a binary file object (use it in a ``with`` block).
    """
    flags = (
        os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    )
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise FileNotFoundError(f"no {what} at {os.fspath(path)}") from None
    except IsADirectoryError:
        raise NotRegularFileError(
            f"{what} {os.fspath(path)} is not a regular file (a directory); refusing to use it"
        ) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise _not_regular(what, path, st.st_mode)
        if max_bytes is not None and st.st_size > max_bytes:
            raise ResourceLimitError(
                f"{what} {os.fspath(path)} has {st.st_size} bytes, above the limit max_bytes={max_bytes}; "
                "pass a larger max_bytes to read a file you trust",
                limit_name="max_bytes",
                value=st.st_size,
                limit=max_bytes,
            )
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular_file(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_JSON_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` bytes (see :func:`open_regular_file`);
    a file that grows past the limit while it is read is refused too."""
    max_bytes = positive_int("max_bytes", max_bytes)
    with open_regular_file(path, what, max_bytes) as fh:
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise ResourceLimitError(
            f"{what} {os.fspath(path)} grew above the limit max_bytes={max_bytes} while it was read",
            limit_name="max_bytes",
            value=len(data),
            limit=max_bytes,
        )
    return data


def read_json_file(path: str | os.PathLike, what: str = "JSON file", max_bytes: int = MAX_JSON_BYTES) -> Any:
    """A bounded, non-blocking read of a JSON file (see :func:`read_regular_file`).

    Invalid UTF-8 or JSON, ``NaN``/``Infinity`` literals and nesting too deep to parse raise
    :class:`FileFormatError` naming the file; check the structure you expect yourself.
    """
    data = read_regular_file(path, what, max_bytes)

    def no_constants(name: str) -> Any:
        raise ValueError(f"non-standard JSON constant {name}")

    try:
        return json.loads(data.decode("utf-8"), parse_constant=no_constants)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise FileFormatError(f"{what} {os.fspath(path)} is not valid JSON: {exc}") from None


# -- environment -----------------------------------------------------------------------------------
def env_int(name: str, default: int, minimum: int = 1, maximum: int | None = None) -> int:
    """The integer in environment variable ``name`` (``default`` if unset or empty).

    Anything that is not a plain decimal integer in ``[minimum, maximum]`` raises
    :class:`EnvironmentVariableError` naming the variable, its value and what is expected.
    """
    raw = os.environ.get(name)
    if raw is None or raw.strip() == "":
        return default
    text = raw.strip()
    expected = f"an integer >= {minimum}" + ("" if maximum is None else f" and <= {maximum}")
    if not re.fullmatch(r"[+-]?[0-9]{1,30}", text):
        raise EnvironmentVariableError(f"environment variable {name}={short_repr(raw)} must be {expected}")
    value = int(text)
    if value < minimum or (maximum is not None and value > maximum):
        raise EnvironmentVariableError(f"environment variable {name}={short_repr(raw)} must be {expected}")
    return value


# -- bounded messages --------------------------------------------------------------------------------
MAX_REPR_CHARS = 200
"""Longest rendering of a user's value in an error message (:func:`short_repr`)."""


def short_repr(value: Any, limit: int = MAX_REPR_CHARS) -> str:
    """``repr(value)`` cut to at most about ``limit`` characters, in bounded time and memory.

    Nested containers are rendered a few levels and items deep only (``reprlib``), so a value built
    from shared references (a YAML alias bomb, a million-element list) never expands in a message.
    """
    import reprlib

    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 8, 8, 8, 8
    r.maxstring = r.maxother = r.maxlong = max(limit // 2, 20)
    if isinstance(value, np.ndarray):
        text = f"array(shape={value.shape}, dtype={value.dtype})"
    else:
        try:
            text = r.repr(value)
        except Exception:  # noqa: BLE001 - a __repr__ that fails must not hide the real error
            text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."
