"""One safe model format for every learner and generator: ``.npz`` arrays + a versioned JSON header.

No pickle is involved anywhere. A type takes part by registering itself and describing its state::

    @persistence.register("SEDS")
    class SEDS:
        def get_state(self) -> tuple[dict, dict[str, np.ndarray]]: ...   # JSON config, named arrays
        @classmethod
        def from_state(cls, config, arrays) -> "SEDS": ...

Objects nest (an RDS holds its base DS) through :func:`pack` / :func:`unpack`, which prefix the inner
object's arrays. The header carries a SHA-256 over itself and every array, so an edited, truncated or
forged file is refused with ``ValueError``.

Limits on loading (a forged file can declare huge arrays that compress to nothing): the arrays may
hold at most ``max_bytes`` bytes uncompressed (default :data:`MAX_BYTES`, 64 MiB) and at most
``max_rows`` rows each (default :data:`MAX_ROWS`, 20 000; a GP is refitted from its training points on
load, which is cubic in their number). Both are checked before any array is decompressed; pass larger
limits to load a file you trust.

Saving never loses what a user had: the file is written to a temporary file beside the target,
flushed and ``fsync``-ed, then renamed over it; a symlink is followed (its target is replaced, the
link kept); an existing file's permission bits are kept; a path that exists but is not a regular
file (a directory, a device) is refused; no temporary file is left behind on any error.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import stat
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_BYTES",
    "MAX_ROWS",
    "Persistable",
    "register",
    "registered_types",
    "pack",
    "unpack",
    "save",
    "load",
    "atomic_write_bytes",
    "Saveable",
]

FORMAT = "rds-gym/model"
FORMAT_VERSION = 2
MAX_BYTES = 64 * 1024 * 1024
MAX_ROWS = 20_000
_HEADER = "__header__"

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
        raise ValueError("malformed packed object: expected a dict with 'type' and 'config'")
    cls = _TYPES.get(cfg["type"])
    if cls is None:
        raise ValueError(f"unknown model type {cfg['type']!r}; known: {sorted(_TYPES)}")
    pre = f"{prefix}/" if prefix else ""
    names = cfg.get("arrays", [])
    try:
        own = {k: arrays[pre + k] for k in names}
    except KeyError as exc:
        raise ValueError(f"model file lacks the array {exc.args[0]!r}") from None
    return cls.from_state(cfg["config"], own)  # type: ignore[attr-defined]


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


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` so that ``path`` holds either its old content or all of ``data``.

    Follows a symlink to its target, keeps an existing file's permission bits, refuses to replace
    anything that is not a regular file, fsyncs the data (and the directory) before and after the
    rename, and removes its temporary file on any error.
    """
    target = Path(os.path.realpath(path))
    mode: int | None = None
    try:
        st = os.stat(target)
    except FileNotFoundError:
        pass
    else:
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"refusing to replace {target}: it exists and is not a regular file")
        mode = stat.S_IMODE(st.st_mode)
    directory = target.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"directory {directory} does not exist")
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
    with contextlib.suppress(OSError):
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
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
        """Read an object of this class written by :meth:`save`; a corrupted, tampered or oversized
        file raises ``ValueError``, one holding another type ``TypeError``."""
        obj: S = load(path, cls, **limits)
        return obj


def read_header(path: str | os.PathLike) -> dict:
    """The JSON header of a model file (type, config, metadata) without building the model."""
    return _read(path, MAX_BYTES, MAX_ROWS, header_only=True)[0]


def _read(
    path: str | os.PathLike, max_bytes: int, max_rows: int, header_only: bool = False
) -> tuple[dict, dict[str, np.ndarray]]:
    path = Path(path)
    bad = f"{path} is not a valid rds-gym model file"
    if not path.exists():
        raise FileNotFoundError(f"no model file at {path}")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"{bad}: {exc}") from None
    with zf:
        infos = {i.filename.removesuffix(".npy"): i for i in zf.infolist()}
        if _HEADER not in infos:
            raise ValueError(f"{bad}: no header")
        total = sum(i.file_size for i in infos.values())
        if total > max_bytes:
            raise ValueError(
                f"{path} holds {total} bytes of arrays uncompressed, above the limit max_bytes={max_bytes}; "
                "pass a larger max_bytes to load a file you trust"
            )
        try:
            with zf.open(infos[_HEADER]) as fh:
                blob = np.lib.format.read_array(fh, allow_pickle=False)
            header = json.loads(bytes(blob.astype(np.uint8)).decode())
        except Exception as exc:
            raise ValueError(f"{bad}: unreadable header ({exc})") from None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            fmt = header.get("format") if isinstance(header, dict) else header
            raise ValueError(f"{bad}: unknown format {fmt!r}")
        if header.get("version") != FORMAT_VERSION:
            raise ValueError(
                f"{bad}: format version {header.get('version')}, this rds-gym reads {FORMAT_VERSION}"
            )
        shapes = header.get("shapes")
        if not isinstance(shapes, dict) or set(shapes) != set(infos) - {_HEADER}:
            raise ValueError(f"{bad}: the header's array list does not match the file's arrays")
        for key, (shape, _dtype) in shapes.items():
            if shape and shape[0] > max_rows:
                raise ValueError(
                    f"{path}: array {key!r} has {shape[0]} rows, above the limit max_rows={max_rows}; "
                    "pass a larger max_rows to load a file you trust"
                )
        if header_only:
            return header, {}
        arrays: dict[str, np.ndarray] = {}
        try:
            for key in shapes:
                with zf.open(infos[key]) as fh:
                    arrays[key] = np.lib.format.read_array(fh, allow_pickle=False)
        except Exception as exc:
            raise ValueError(f"{bad}: unreadable array ({exc})") from None
    for key, (shape, dtype) in shapes.items():
        if list(arrays[key].shape) != list(shape) or arrays[key].dtype.str != dtype:
            raise ValueError(f"{bad}: array {key!r} does not match its declared shape or dtype")
    if header.get("sha256") != _digest(header, arrays):
        raise ValueError(f"{bad}: checksum mismatch, the header or the arrays were modified")
    return header, arrays


def load(
    path: str | os.PathLike,
    expected: type | tuple[type, ...] | None = None,
    *,
    max_bytes: int = MAX_BYTES,
    max_rows: int = MAX_ROWS,
) -> Any:
    """Read an object written by :func:`save`.

    ``expected``: the class(es) the caller wants; another type raises ``TypeError`` naming both.
    A corrupted, tampered or oversized file raises ``ValueError`` (see the module docs for limits).
    """
    header, arrays = _read(path, max_bytes, max_rows)
    model = header.get("model")
    try:
        obj = unpack(model, arrays)  # type: ignore[arg-type]
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"{path} is not a valid rds-gym model file: malformed field {exc}") from None
    if expected is not None and not isinstance(obj, expected):
        names = expected.__name__ if isinstance(expected, type) else "/".join(t.__name__ for t in expected)
        raise TypeError(f"{path} holds a {type(obj).__name__}, expected {names}")
    return obj
