"""Limits on untrusted inputs: what a file expands to, and the allocations its numbers ask for.

A small file can expand to gigabytes: a zip whose members (or the zips inside them) inflate far beyond
the archive's size, a compressed stream, a YAML document whose aliases repeat one node exponentially
or nest without end. And a few numbers in a config (``net_arch``, ``buffer_size``) become allocations.
Each check here counts what would be built *before* building it and raises
:class:`~rds_gym.validation.ResourceLimitError` (naming the limit and how to raise it) or
:class:`~rds_gym.validation.FileFormatError`; :func:`safe_yaml_load` is ``yaml.safe_load`` with both
YAML bounds, :func:`yaml_number` reads YAML 1.1's ``3e-4`` (a string there) as the number it means.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from rds_gym.validation import FileFormatError, ResourceLimitError, positive_int, short_repr

__all__ = [
    "MAX_BUFFER_ELEMENTS",
    "MAX_LAYER_WIDTH",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "buffer_elements",
    "network_parameters",
    "safe_yaml_load",
    "stream_inflated_bytes",
    "yaml_depth",
    "yaml_expanded_nodes",
    "yaml_number",
    "zip_uncompressed_bytes",
]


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
