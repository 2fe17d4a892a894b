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
:func:`env_int`.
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
    "safe_yaml_load",
    "yaml_depth",
    "yaml_expanded_nodes",
    "yaml_number",
    "zip_uncompressed_bytes",
    "stream_inflated_bytes",
    "network_parameters",
    "buffer_elements",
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


# -- what a file expands to --------------------------------------------------------------------------
def zip_uncompressed_bytes(zf: Any, max_bytes: int, what: str = "archive", depth: int = 2) -> int:
    """The uncompressed size of the members of the open ``zipfile.ZipFile`` ``zf``, the members of
    the zip archives among them counted too (``depth`` levels: PyTorch's ``.pth`` files are zips
    whose tensors may be deflated). Above ``max_bytes`` raises :class:`ResourceLimitError` before
    anything is decompressed; only the central directories are read (a nested zip's bytes are read
    once, bounded by ``max_bytes`` already checked on the outer level).
    """
    import io
    import zipfile

    infos = zf.infolist()
    if len(infos) > 10_000:
        raise ResourceLimitError(
            f"{what} has {len(infos)} members, above the limit 10000", limit_name="members",
            value=len(infos), limit=10_000,
        )  # fmt: skip
    total = sum(int(i.file_size) for i in infos)
    if total > max_bytes:
        raise ResourceLimitError(
            f"{what} expands to {total} bytes uncompressed, above the limit {max_bytes}",
            limit_name="max_bytes", value=total, limit=max_bytes,
        )  # fmt: skip
    if depth <= 0:
        return total
    for info in infos:
        with zf.open(info) as fh:
            magic = fh.read(4)
        if magic != b"PK\x03\x04":
            continue
        try:
            inner = zipfile.ZipFile(io.BytesIO(zf.read(info)))
        except zipfile.BadZipFile:
            continue
        with inner:
            nested = zip_uncompressed_bytes(inner, max_bytes, f"{what}:{info.filename}", depth - 1)
        total += nested
        if total > max_bytes:
            raise ResourceLimitError(
                f"{what} expands to more than {max_bytes} bytes uncompressed ({info.filename} alone "
                f"holds {nested} bytes of compressed members)",
                limit_name="max_bytes", value=total, limit=max_bytes,
            )  # fmt: skip
    return total


def stream_inflated_bytes(chunks: Any, max_bytes: int, what: str = "compressed data") -> int:
    """The size ``zlib`` data (an iterable of byte chunks) inflates to, counted without keeping it;
    above ``max_bytes`` raises :class:`ResourceLimitError` as soon as the count passes it.
    Malformed data raises :class:`FileFormatError`."""
    import zlib

    d = zlib.decompressobj()
    total = 0
    try:
        for chunk in chunks:
            buf = chunk
            while buf:
                out = d.decompress(buf, 1 << 20)
                total += len(out)
                if total > max_bytes:
                    raise ResourceLimitError(
                        f"{what} inflates to more than {max_bytes} bytes, above the limit",
                        limit_name="max_bytes", value=total, limit=max_bytes,
                    )  # fmt: skip
                buf = d.unconsumed_tail
            if d.eof:
                break
        total += len(d.flush())
    except zlib.error as exc:
        raise FileFormatError(f"{what} is not valid zlib data: {exc}") from None
    return total


MAX_YAML_NODES = 200_000
"""Largest number of nodes a YAML document may expand to, aliases counted as often as used."""


def yaml_expanded_nodes(node: Any, limit: int = MAX_YAML_NODES, what: str = "YAML document") -> int:
    """The number of nodes of a composed YAML ``node`` graph with every alias expanded, computed in
    time linear in the graph (not in the expansion); above ``limit`` raises
    :class:`ResourceLimitError`, a recursive alias :class:`FileFormatError`."""
    import yaml  # type: ignore[import-untyped]

    sizes: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[Any, bool]] = [(node, False)]
    while stack:
        n, done = stack.pop()
        key = id(n)
        if done:
            active.discard(key)
            if isinstance(n, yaml.SequenceNode):
                children = list(n.value)
            elif isinstance(n, yaml.MappingNode):
                children = [c for pair in n.value for c in pair]
            else:
                children = []
            size = 1 + sum(sizes[id(c)] for c in children)
            sizes[key] = size
            if size > limit:
                raise ResourceLimitError(
                    f"{what} expands to more than {limit} nodes (aliases counted each time they are "
                    "used): refused",
                    limit_name="max_nodes", value=size, limit=limit,
                )  # fmt: skip
            continue
        if key in sizes:
            continue
        if key in active:
            raise FileFormatError(f"{what} holds a recursive alias (a node that contains itself)")
        active.add(key)
        stack.append((n, True))
        if isinstance(n, yaml.SequenceNode):
            stack.extend((c, False) for c in n.value if id(c) not in sizes)
        elif isinstance(n, yaml.MappingNode):
            stack.extend((c, False) for pair in n.value for c in pair if id(c) not in sizes)
    return sizes.get(id(node), 0)


MAX_YAML_DEPTH = 64
"""Deepest nesting of sequences / mappings a YAML document may have (the project's files: < 6)."""


def yaml_depth(
    text: str, loader: Any = None, what: str = "YAML document", limit: int = MAX_YAML_DEPTH
) -> int:
    """The deepest nesting of ``text``'s collections, read from the parser's event stream (which
    does not recurse, unlike the composer); above ``limit`` raises :class:`ResourceLimitError`."""
    import yaml

    ld = (loader or yaml.SafeLoader)(text)
    depth = deepest = 0
    try:
        while ld.check_event():
            event = ld.get_event()
            if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                depth += 1
                if depth > limit:
                    raise ResourceLimitError(
                        f"{what} nests collections more than {limit} levels deep: refused",
                        limit_name="max_depth", value=depth, limit=limit,
                    )  # fmt: skip
                deepest = max(deepest, depth)
            elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                depth -= 1
    finally:
        ld.dispose()
    return deepest


def safe_yaml_load(
    text: str, loader: Any = None, what: str = "YAML document", max_nodes: int = MAX_YAML_NODES
) -> Any:
    """``yaml.load(text, loader)`` (default ``yaml.SafeLoader``) after checking that the document
    nests at most :data:`MAX_YAML_DEPTH` levels (:func:`yaml_depth`) and, aliases expanded, has at
    most ``max_nodes`` nodes (:func:`yaml_expanded_nodes`), so a few hundred bytes of nested aliases
    cannot become gigabytes when the value is copied or printed. Either limit raises
    :class:`ResourceLimitError`; malformed YAML raises ``yaml.YAMLError``."""
    import yaml

    cls = loader or yaml.SafeLoader
    yaml_depth(text, cls, what)
    ld = cls(text)
    try:
        node = ld.get_single_node()
        if node is None:
            return None
        yaml_expanded_nodes(node, max_nodes, what)
        return ld.construct_document(node)
    finally:
        ld.dispose()


_FLOAT_WITHOUT_DOT = re.compile(r"[-+]?[0-9]+(\.[0-9]*)?[eE][-+]?[0-9]+")


def yaml_number(value: Any) -> Any:
    """``value``, except a string YAML 1.1 leaves unread although it is a number (``"3e-4"``: PyYAML
    wants a dot, ``3.0e-4``), which becomes that float."""
    if isinstance(value, str) and len(value) < 64 and _FLOAT_WITHOUT_DOT.fullmatch(value.strip()):
        return float(value)
    return value


# -- sizes that become allocations -------------------------------------------------------------------
MAX_LAYER_WIDTH = 100_000
MAX_BUFFER_ELEMENTS = 100_000_000
"""Largest number of floats a rollout / replay buffer may hold (``n_steps * n_envs`` or
``buffer_size * n_envs`` times the observation and action sizes): 400 MB of float32."""


def network_parameters(name: str, net_arch: Any, n_in: int, n_out: int, max_parameters: int) -> int:
    """An upper estimate of the parameters of SB3 MLP(s) with ``net_arch`` (a list of widths, or a
    dict of them: ``pi``/``vf``/``qf``) between ``n_in`` inputs and ``n_out`` outputs; a malformed
    architecture raises ``ValueError``, one above ``max_parameters`` :class:`ResourceLimitError`,
    before anything is built."""
    if net_arch is None:
        return 0
    if isinstance(net_arch, Mapping):
        lists = list(net_arch.values())
    else:
        lists = [net_arch]
    total = 0
    for widths in lists:
        if not isinstance(widths, (list, tuple)) or len(widths) > 100:
            raise ValueError(f"{name} must be a list of at most 100 layer widths, got {short_repr(widths)}")
        prev = n_in + n_out  # a critic reads the action too
        for w in widths:
            width = positive_int(f"{name} layer width", w, maximum=MAX_LAYER_WIDTH)
            total += (prev + 1) * width
            prev = width
        total += (prev + 1) * max(n_out, 1)
    if len(lists) == 1:
        total *= 2  # one list shared by actor and critic: two networks
    if total > max_parameters:
        raise ResourceLimitError(
            f"{name}={short_repr(net_arch)} builds about {total} parameters, above the limit "
            f"{max_parameters}",
            limit_name="net_arch", value=total, limit=max_parameters,
        )  # fmt: skip
    return total


def buffer_elements(
    settings: Mapping[str, Any], n_obs: int, n_act: int, limit: int = MAX_BUFFER_ELEMENTS
) -> int:
    """The floats the rollout / replay buffer of ``settings`` (``n_steps``, ``n_envs``,
    ``buffer_size``, ``batch_size``; missing or ``None`` entries are skipped) would allocate;
    above ``limit`` raises :class:`ResourceLimitError` naming the setting (instead of a
    ``MemoryError`` once SB3 allocates it)."""

    def get(key: str) -> int | None:
        v = settings.get(key)
        if v is None:
            return None
        if isinstance(v, str):
            raise TypeError(f"{key} must be an integer, got {short_repr(v)}")
        return positive_int(key, v, maximum=10**15)

    n_envs = get("n_envs") or 1
    per_step = 2 * max(n_obs, 1) + max(n_act, 1) + 4
    worst = 0
    for key in ("n_steps", "buffer_size", "batch_size"):
        n = get(key)
        if n is None:
            continue
        elements = n * n_envs * per_step
        if elements > limit:
            raise ResourceLimitError(
                f"{key}={n} (with n_envs={n_envs}) would allocate {elements} floats, above the limit "
                f"{limit}: use a smaller {key}",
                limit_name=key, value=n, limit=limit // (n_envs * per_step),
            )  # fmt: skip
        worst = max(worst, elements)
    return worst
