"""One safe model format for every learner and generator: ``.npz`` arrays + a versioned JSON header.

No pickle is involved anywhere. A type takes part by registering itself and describing its state::

    @persistence.register("SEDS")
    class SEDS:
        def get_state(self) -> tuple[dict, dict[str, np.ndarray]]: ...   # JSON config, named arrays
        @classmethod
        def from_state(cls, config, arrays) -> "SEDS": ...

Objects nest (an RDS holds its base DS) through :func:`pack` / :func:`unpack`, which prefix the inner
object's arrays. The header carries a SHA-256 over itself and every array, so an edited, truncated or
damaged file is refused with :class:`~rds_gym.validation.FileFormatError` (a ``ValueError``). The
checksum is no signature: anyone can forge a consistent file, so loading also bounds what it will
read and compute.

Limits on loading, each raising :class:`~rds_gym.validation.ResourceLimitError` (a ``ValueError``)
that names the limit; pass a larger value to load a file you trust:

* ``max_bytes`` (default :data:`MAX_BYTES`, 64 MiB): the arrays' total size uncompressed, checked
  before any array is decompressed (a forged file can declare huge arrays that compress to nothing);
* ``max_rows`` (default :data:`MAX_ROWS`, 20 000): rows of any one array, checked likewise;
* ``max_train_points`` (default :data:`MAX_TRAIN_POINTS`, 5 000): the training points of all Gaussian
  processes that building the model factorises, counted through :func:`charge_train_points` before
  each factorisation. A GP is refitted from its training points on load, and a Cholesky factor of
  ``n`` points costs ``8 n^2`` bytes and ``n^3 / 3`` flops: 20 000 forged rows (2 KB on disk) would
  take 3.2 GB per matrix and 64 times as long as 5 000, which take 200 MB (measured, single-threaded,
  on the project's 2-core machine shared by 7 jobs: 2 000 points 2.8 s, 5 000 points 28 s);
* ``max_depth`` (default :data:`MAX_DEPTH`, 32): how deeply packed objects nest.

Only regular files are read: a FIFO, device or directory is refused before it is opened
(:class:`~rds_gym.validation.NotRegularFileError`), so a load never blocks.

Saving never loses what a user had: the file is written to a temporary file beside the target,
flushed and ``fsync``-ed, then renamed over it; a symlink is followed (its target is replaced, the
link kept); an existing file's permission bits are kept; a path that exists but is not a regular
file (a directory, a device, a FIFO) is refused; no temporary file is left behind on any error.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import io
import json
import os
import reprlib
import stat
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from rds_gym.validation import (
    FileFormatError,
    NotRegularFileError,
    ResourceLimitError,
    check_not_symlink,
    check_replaceable,
    open_regular_file,
    positive_int,
)

__all__ = [
    "checkout_results",
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_BYTES",
    "MAX_ROWS",
    "MAX_TRAIN_POINTS",
    "MAX_DEPTH",
    "charge_train_points",
    "read_header",
    "FileFormatError",
    "NotRegularFileError",
    "ResourceLimitError",
    "Persistable",
    "register",
    "registered_types",
    "pack",
    "unpack",
    "save",
    "load",
    "atomic_write_bytes",
    "fsync_dir",
    "Saveable",
]

FORMAT = "rds-gym/model"
FORMAT_VERSION = 2
MAX_BYTES = 64 * 1024 * 1024
MAX_ROWS = 20_000
MAX_TRAIN_POINTS = 5_000
"""Default of ``max_train_points``: GP training points one load may factorise, summed over every GP in
the file. The project's own models hold at most a few hundred per GP (LASA: 3 demonstrations x 90
points = 270; 7 x 100 = 700 with every demonstration), and ML-II is refused above 2 000
(:data:`rds_gym.gp.MAX_OPTIMIZE_POINTS`): 5 000 leaves room for models grown incrementally while
bounding a load at ~200 MB for the factor (n^3 time: 28 s measured on a loaded 2-core machine)."""
MAX_DEPTH = 32
"""Default of ``max_depth``: how deeply packed objects may nest (an RDS on an RDS on a DS is depth 3)."""
_HEADER = "__header__"


class _LoadBudget:
    """What the load in progress may still compute."""

    def __init__(self, path: str, max_train_points: int, max_depth: int) -> None:
        self.path = path
        self.max_train_points = max_train_points
        self.max_depth = max_depth
        self.train_points = 0
        self.depth = 0


_BUDGET: contextvars.ContextVar[_LoadBudget | None] = contextvars.ContextVar("rds_gym_load", default=None)


def charge_train_points(n: int, what: str = "a Gaussian process") -> None:
    """Count ``n`` training points that building a loaded model is about to factorise.

    Call it before the work (``GaussianProcess.fit`` and ``add`` do). Outside :func:`load` it does
    nothing; inside, once the points of the file's models together exceed the load's
    ``max_train_points`` it raises :class:`~rds_gym.validation.ResourceLimitError` naming the file
    and the limit, before anything was allocated.
    """
    budget = _BUDGET.get()
    if budget is None:
        return
    budget.train_points += int(n)
    if budget.train_points > budget.max_train_points:
        raise ResourceLimitError(
            f"{budget.path}: loading it would factorise {budget.train_points} GP training points "
            f"({what} holds {int(n)}), above the limit max_train_points={budget.max_train_points} "
            f"(a Cholesky factor of n points takes 8 n^2 bytes and n^3/3 flops); pass a larger "
            "max_train_points to load a file you trust",
            limit_name="max_train_points",
            value=budget.train_points,
            limit=budget.max_train_points,
        )


_TYPES: dict[str, type] = {}
T = TypeVar("T", bound=type)


@runtime_checkable
class Persistable(Protocol):
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]: ...

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> Any: ...


def register(name: str) -> Callable[[T], T]:
    """Class decorator: make the class saveable under the type name ``name``."""

    def deco(cls: T) -> T:
        if not (hasattr(cls, "get_state") and hasattr(cls, "from_state")):
            raise TypeError(f"{cls.__name__} needs get_state() and from_state() to be registered")
        old = _TYPES.get(name)
        if old is not None and old.__qualname__ != cls.__qualname__:
            raise ValueError(f"persistence type name {name!r} is already used by {old.__qualname__}")
        _TYPES[name] = cls
        cls._persistence_type = name  # type: ignore[attr-defined]
        return cls

    return deco


def registered_types() -> dict[str, type]:
    """Type name -> class, for every registered type."""
    return dict(_TYPES)


def _type_name(obj: Any) -> str:
    name = getattr(type(obj), "_persistence_type", None)
    if name is None or _TYPES.get(name) is not type(obj):
        raise TypeError(f"cannot save a {type(obj).__name__}: it is not a registered persistence type")
    return name


def pack(obj: Any, prefix: str = "") -> tuple[dict, dict[str, np.ndarray]]:
    """``obj``'s type, config and arrays, the arrays' names prefixed with ``prefix/``."""
    name = _type_name(obj)
    config, arrays = obj.get_state()
    pre = f"{prefix}/" if prefix else ""
    out = {}
    for key, arr in arrays.items():
        out[pre + key] = np.ascontiguousarray(arr)
    return {"type": name, "config": config, "arrays": sorted(arrays)}, out


def unpack(cfg: dict, arrays: dict[str, np.ndarray], prefix: str = "") -> Any:
    """Inverse of :func:`pack`: rebuild the object from its packed config and the (prefixed) arrays."""
    if not isinstance(cfg, dict) or "type" not in cfg or "config" not in cfg:
        raise FileFormatError("malformed packed object: expected a dict with 'type' and 'config'")
    kind = cfg["type"]
    cls = _TYPES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise FileFormatError(f"unknown model type {kind!r}; known: {sorted(_TYPES)}")
    pre = f"{prefix}/" if prefix else ""
    names = cfg.get("arrays", [])
    if not isinstance(names, list) or not all(isinstance(k, str) for k in names):
        raise FileFormatError(f"malformed packed {kind}: 'arrays' must be a list of names, got {names!r}")
    try:
        own = {k: arrays[pre + k] for k in names}
    except KeyError as exc:
        raise FileFormatError(f"model file lacks the array {exc.args[0]!r}") from None
    budget = _BUDGET.get()
    if budget is not None:
        if budget.depth >= budget.max_depth:
            raise ResourceLimitError(
                f"{budget.path}: packed objects nest deeper than max_depth={budget.max_depth}; pass a "
                "larger max_depth to load a file you trust",
                limit_name="max_depth",
                value=budget.depth + 1,
                limit=budget.max_depth,
            )
        budget.depth += 1
    try:
        return cls.from_state(cfg["config"], own)  # type: ignore[attr-defined]
    finally:
        if budget is not None:
            budget.depth -= 1


def _digest(header: dict, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({k: v for k, v in header.items() if k != "sha256"}, sort_keys=True).encode())
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype.str).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def checkout_results() -> Path | None:
    """The ``results/`` folder of the source checkout this package is imported from (its committed
    results), or ``None`` for an installed package (a wheel has no results beside it)."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file() and (root / "results").is_dir():
        return root / "results"
    return None


def fsync_dir(directory: str | os.PathLike) -> None:
    """Flush ``directory``'s entries (a rename is durable only once its directory is synced); best effort."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` so that ``path`` holds either its old content or all of ``data``.

    Refuses a ``path`` that is a symbolic link (:class:`~rds_gym.validation.SymlinkError`: writing
    would replace the link's target, wherever it points) and anything that is not a regular file
    (:class:`~rds_gym.validation.NotRegularFileError`), keeps an existing file's permission bits,
    fsyncs the data (and the directory) before and after the rename, and removes its temporary file
    on any error.
    """
    check_not_symlink(path)
    target = Path(os.path.realpath(path))
    check_replaceable(target)  # NotRegularFileError for a FIFO, device, directory; parent must exist
    mode: int | None = None
    with contextlib.suppress(FileNotFoundError):
        mode = stat.S_IMODE(os.stat(target).st_mode)
    directory = target.parent
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(directory)
    return Path(path)


def save(obj: Any, path: str | os.PathLike, metadata: dict | None = None) -> Path:
    """Write ``obj`` (a registered type) to ``path`` in the one model format; returns ``path``.

    ``metadata`` (JSON-able) is stored in the header, e.g. the environment and shape an agent was
    built for; :func:`load` checks nothing in it, callers do.
    """
    model, arrays = pack(obj)
    header: dict[str, Any] = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "model": model,
        "metadata": metadata or {},
        "shapes": {k: [list(a.shape), a.dtype.str] for k, a in arrays.items()},
    }
    for key, a in arrays.items():
        if a.dtype.kind not in "biuf":
            raise TypeError(f"array {key!r} has dtype {a.dtype}; only numeric arrays are saved (no pickle)")
    header["sha256"] = _digest(header, arrays)
    buf = io.BytesIO()
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8)
    members: dict[str, Any] = {_HEADER: blob, **arrays}
    np.savez(buf, **members)
    return atomic_write_bytes(path, buf.getvalue())


S = TypeVar("S", bound="Saveable")


class Saveable:
    """Mixin: ``obj.save(path)`` and ``Class.load(path, **limits)`` through :func:`save` / :func:`load`."""

    def save(self, path: str | os.PathLike) -> Path:
        """Write this object to ``path`` in the one model format (see :mod:`rds_gym.persistence`)."""
        return save(self, path)

    @classmethod
    def load(cls: type[S], path: str | os.PathLike, **limits: int) -> S:
        """Read an object of this class written by :meth:`save`; a corrupted or tampered file raises
        :class:`~rds_gym.validation.FileFormatError`, one above a limit (``max_bytes``, ``max_rows``,
        ``max_train_points``, ``max_depth``: see :func:`load`)
        :class:`~rds_gym.validation.ResourceLimitError` (both ``ValueError``), one holding another
        type ``TypeError``."""
        obj: S = load(path, cls, **limits)
        return obj


def read_header(path: str | os.PathLike) -> dict:
    """The JSON header of a model file (type, config, metadata) without building the model."""
    return _read(path, MAX_BYTES, MAX_ROWS, header_only=True)[0]


def _declared_shapes(bad: str, shapes: Any, members: set[str]) -> dict[str, tuple[tuple[int, ...], str]]:
    """The header's ``shapes`` entry checked for type: ``{name: (shape, dtype string)}``."""
    if not isinstance(shapes, dict) or set(shapes) != members:
        raise FileFormatError(f"{bad}: the header's array list does not match the file's arrays")
    out: dict[str, tuple[tuple[int, ...], str]] = {}
    for key, entry in shapes.items():
        ok = isinstance(entry, list) and len(entry) == 2 and isinstance(entry[0], list)
        ok = ok and isinstance(entry[1], str) and len(entry[1]) <= 16
        ok = ok and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in entry[0])
        if not ok or len(entry[0]) > 32:
            raise FileFormatError(f"{bad}: malformed shape entry for array {key!r}: {str(entry)[:80]}")
        out[key] = (tuple(entry[0]), entry[1])
    return out


def _read(
    path: str | os.PathLike, max_bytes: int, max_rows: int, header_only: bool = False
) -> tuple[dict, dict[str, np.ndarray]]:
    path = Path(path)
    bad = f"{path} is not a valid rds-gym model file"
    # A FIFO or device is refused before anything reads from it (no hang); FileNotFoundError if absent.
    fh = open_regular_file(path, "model file")
    try:
        zf = zipfile.ZipFile(fh)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        fh.close()
        raise FileFormatError(f"{bad}: {exc}") from None
    with fh, zf:
        infos = {i.filename.removesuffix(".npy"): i for i in zf.infolist()}
        if _HEADER not in infos:
            raise FileFormatError(f"{bad}: no header")
        total = sum(i.file_size for i in infos.values())
        if total > max_bytes:
            raise ResourceLimitError(
                f"{path} holds {total} bytes of arrays uncompressed, above the limit max_bytes={max_bytes}; "
                "pass a larger max_bytes to load a file you trust",
                limit_name="max_bytes",
                value=total,
                limit=max_bytes,
            )
        try:
            with zf.open(infos[_HEADER]) as member:
                blob = np.lib.format.read_array(member, allow_pickle=False)
            header = json.loads(bytes(blob.astype(np.uint8)).decode())
        except Exception as exc:
            raise FileFormatError(f"{bad}: unreadable header ({exc})") from None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            fmt = header.get("format") if isinstance(header, dict) else header
            raise FileFormatError(f"{bad}: unknown format {reprlib.repr(fmt)}")
        version = header.get("version")
        if version != FORMAT_VERSION or type(version) is not int:
            raise FileFormatError(
                f"{bad}: format version {reprlib.repr(version)} ({type(version).__name__}); "
                f"this rds-gym reads version {FORMAT_VERSION} (int) only"
            )
        shapes = _declared_shapes(bad, header.get("shapes"), set(infos) - {_HEADER})
        for key, (shape, _dtype) in shapes.items():
            if shape and shape[0] > max_rows:
                raise ResourceLimitError(
                    f"{path}: array {key!r} has {shape[0]} rows, above the limit max_rows={max_rows}; "
                    "pass a larger max_rows to load a file you trust",
                    limit_name="max_rows",
                    value=shape[0],
                    limit=max_rows,
                )
        if header_only:
            return header, {}
        arrays: dict[str, np.ndarray] = {}
        try:
            for key in shapes:
                with zf.open(infos[key]) as member:
                    arrays[key] = np.lib.format.read_array(member, allow_pickle=False)
        except Exception as exc:
            raise FileFormatError(f"{bad}: unreadable array ({exc})") from None
    for key, (shape, dtype) in shapes.items():
        if arrays[key].shape != shape or arrays[key].dtype.str != dtype:
            raise FileFormatError(f"{bad}: array {key!r} does not match its declared shape or dtype")
        if arrays[key].dtype.kind not in "biuf":
            raise FileFormatError(f"{bad}: array {key!r} has dtype {arrays[key].dtype}; only numeric arrays")
    if header.get("sha256") != _digest(header, arrays):
        raise FileFormatError(f"{bad}: checksum mismatch, the header or the arrays were modified")
    return header, arrays


def load(
    path: str | os.PathLike,
    expected: type | tuple[type, ...] | None = None,
    *,
    max_bytes: int = MAX_BYTES,
    max_rows: int = MAX_ROWS,
    max_train_points: int = MAX_TRAIN_POINTS,
    max_depth: int = MAX_DEPTH,
) -> Any:
    """Read an object written by :func:`save`.

    ``expected``: the class(es) the caller wants; another type raises ``TypeError`` naming both.
    A corrupted or tampered file raises :class:`~rds_gym.validation.FileFormatError`, one above a
    limit :class:`~rds_gym.validation.ResourceLimitError` (see the module docs for the limits), a
    path that is not a regular file :class:`~rds_gym.validation.NotRegularFileError`; all three are
    ``ValueError``.
    """
    max_bytes = positive_int("max_bytes", max_bytes)
    max_rows = positive_int("max_rows", max_rows)
    max_train_points = positive_int("max_train_points", max_train_points)
    max_depth = positive_int("max_depth", max_depth)
    header, arrays = _read(path, max_bytes, max_rows)
    model = header.get("model")
    token = _BUDGET.set(_LoadBudget(str(path), max_train_points, max_depth))
    bad = f"{path} is not a valid rds-gym model file"
    try:
        obj = unpack(model, arrays)  # type: ignore[arg-type]
    except ResourceLimitError:
        raise
    except (KeyError, TypeError, IndexError, AttributeError, OverflowError, RecursionError) as exc:
        detail = f"{type(exc).__name__}: {exc}"[:200]
        raise FileFormatError(f"{bad}: malformed field ({detail})") from None
    except ValueError as exc:  # a value the model's own checks refuse (e.g. t_f=-1), or a bad structure
        raise FileFormatError(f"{bad}: {str(exc)[:300]}") from exc
    finally:
        _BUDGET.reset(token)
    if expected is not None and not isinstance(obj, expected):
        names = expected.__name__ if isinstance(expected, type) else "/".join(t.__name__ for t in expected)
        raise TypeError(f"{path} holds a {type(obj).__name__}, expected {names}")
    return obj
