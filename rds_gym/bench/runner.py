"""Bench jobs, the resumable store, and the backends that run jobs in parallel.

A job is one agent on one environment / shape / seed: fit or train it, then evaluate it with the one
protocol (:mod:`rds_gym.bench.evaluate`). Each finished job is one JSON record under ``out/runs/``
(``<job_id>.json``), written atomically by the coordinating process the moment the job finishes, so
an interrupted bench (Ctrl-C, SIGTERM, a full disk, ``kill -9``) loses only the jobs under way. A rerun
skips every job whose record is valid and says ``"status": "ok"``; failed, malformed, copied or edited
records are reported (:func:`check_record`) and recomputed. A failed job is recorded with its error and
the rest go on.

How a job is computed depends on its agent's *kind*, looked up in :data:`AGENT_KINDS` (one table:
``"ds"`` for every registered method, ``"learned"`` for every learned agent of
:data:`rds_gym.agents.variant.REGISTRY`, so a new learned baseline registered there runs here
unchanged); a new kind of agent adds one :func:`register_kind` call and touches nothing here.

Learned agents are evaluated at their **final** checkpoint: the "best" one SB3's evaluation keeps is
selected on the training starts, which the protocol reports as "seen", so it is never used. Their
records carry the resolved hyper-parameters they trained with (``config``, the run's ``config.json``).

Backends: ``"local"`` (worker processes on this machine, the default; they ignore Ctrl-C, which the
coordinator handles, and die with it) and ``"ray"`` (a Ray cluster at ``address``, or a local Ray
instance when no address is given).
"""

from __future__ import annotations

import errno
import json
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rds_gym import validation
from rds_gym.persistence import atomic_write_bytes
from rds_gym.workers import run_in_workers

__all__ = [
    "AGENT_KINDS",
    "AgentKind",
    "Job",
    "RecordError",
    "StoreError",
    "check_out_dir",
    "check_ray_address",
    "check_record",
    "kind_of",
    "load_records",
    "register_kind",
    "run_job",
    "run_jobs",
    "store_record",
]

MAX_RECORD_BYTES = 64 * 2**20
"""A run record larger than this is refused unread (a real one is well under 1 MB)."""


class RecordError(ValueError):
    """A run record that is malformed, edited, or stored under another job's file name."""


class StoreError(OSError):
    """The bench's store cannot be read or written (full disk, a FIFO or directory in place of a file)."""


# -- agent kinds -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AgentKind:
    """How the bench computes the jobs of one kind of agent.

    ``agents`` lists the agent names of this kind, or returns them when called (looked up on use;
    ``None``: every name no other kind claims, that is the registered methods); ``train(job, out)``
    returns the fitted / trained agent and a dictionary with at least ``train_seconds``,
    ``env_samples`` and ``curve``; ``learned`` says whether its ``timesteps`` is part of the job (a
    budget of environment samples). ``new_demonstration`` says how the kind's agents take the
    demonstration the new-demonstration track hands them (their ``with_demonstration``; each agent
    records its own ``demonstration_means`` in its episodes).
    """

    name: str
    agents: tuple[str, ...] | Callable[[], tuple[str, ...]] | None
    train: Callable[[Job, Path], tuple[Any, dict[str, Any]]]
    learned: bool = False
    new_demonstration: str = ""

    def names(self) -> tuple[str, ...] | None:
        """The agent names of this kind (``None``: the fallback kind)."""
        return self.agents() if callable(self.agents) else self.agents


AGENT_KINDS: dict[str, AgentKind] = {}
"""Kind name → :class:`AgentKind`; :func:`kind_of` resolves an agent name through it."""


def register_kind(kind: AgentKind) -> AgentKind:
    """Add ``kind`` to :data:`AGENT_KINDS` (at most one fallback kind, whose ``agents`` is ``None``)."""
    if kind.agents is None and any(k.agents is None and k.name != kind.name for k in AGENT_KINDS.values()):
        raise ValueError(f"agent kind {kind.name!r}: there is already a fallback kind")
    AGENT_KINDS[kind.name] = kind
    return kind


def kind_of(agent: str) -> str:
    """The kind (a key of :data:`AGENT_KINDS`) that computes ``agent``."""
    for kind in AGENT_KINDS.values():
        names = kind.names()
        if names is not None and agent in names:
            return kind.name
    return next((k.name for k in AGENT_KINDS.values() if k.agents is None), "ds")


def _train_ds(job: Job, out: Path) -> tuple[Any, dict[str, Any]]:
    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.agents.ds_settings import fit_bench_agent
    from rds_gym.envs import task_spec

    kwargs: dict[str, Any] = {} if job.shape is None else {"shape": job.shape}
    spec = task_spec(job.env_id, **kwargs)  # the task alone: no simulation to fit a DS agent
    agent = fit_bench_agent(spec, job.agent)
    return agent, {"train_seconds": agent.fit_seconds_, "env_samples": 0, "curve": []}


def _train_learned(job: Job, out: Path) -> tuple[Any, dict[str, Any]]:
    from rds_gym.agents.loading import load_agent
    from rds_gym.agents.training import train

    result = train(job.agent, job.env_id, job.shape, job.timesteps, job.seed, out / "models" / job.job_id)
    # the final checkpoint (see the module notes), through the one loader (nothing unpickled)
    agent = load_agent(Path(result.path), env_id=job.env_id, shape=job.shape)
    curve = result.curve
    if hasattr(curve, "to_dict"):
        curve = curve.to_dict("records")
    return agent, {
        "train_seconds": result.wall_clock_s,
        "env_samples": int(result.env_steps),
        "curve": curve,
        "checkpoint": "final",
        # the hyper-parameters it ran with, so a record outlives a change of its agent's config file
        "config": validation.read_json_file(Path(result.path) / "config.json", "trained agent's config.json"),
    }


def _learned_names() -> tuple[str, ...]:
    from rds_gym.agents.variant import variant_names

    return variant_names()


def _train_reference(job: Job, out: Path) -> tuple[Any, dict[str, Any]]:

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.agents.references import make_reference_agent
    from rds_gym.envs import task_spec

    kwargs: dict[str, Any] = {} if job.shape is None else {"shape": job.shape}
    agent = make_reference_agent(job.agent, task_spec(job.env_id, **kwargs))
    return agent, {"train_seconds": 0.0, "env_samples": 0, "curve": []}


def _reference_names() -> tuple[str, ...]:
    from rds_gym.agents.references import REFERENCE_AGENTS

    return tuple(REFERENCE_AGENTS)


register_kind(
    AgentKind(
        "reference", _reference_names, _train_reference,
        new_demonstration="none: the floors and the ceiling are the same on every track",
    )
)  # fmt: skip
register_kind(
    AgentKind(
        "ds", None, _train_ds,
        new_demonstration="add_demonstration on a copy (incremental methods: RDS keeps the points it "
        "misses by more than c_bar), else a refit on the training demonstrations plus it",
    )
)  # fmt: skip
register_kind(
    AgentKind(
        "learned", _learned_names, _train_learned, learned=True,
        new_demonstration="bc: a copy refitted on its data plus it; the others observe it as their "
        "reference (zero-shot, nothing updated)",
    )
)  # fmt: skip


# -- jobs --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """One bench run. ``agent`` is a registry method name (a DS agent) or a learned agent's name."""

    agent: str
    env_id: str
    shape: str | None
    seed: int = 0
    timesteps: int = 0
    protocol: str = "offsets-v1"
    """The evaluation protocol's name (:data:`rds_gym.protocol.PROTOCOLS`)."""

    @property
    def kind(self) -> str:
        return kind_of(self.agent)

    @property
    def job_id(self) -> str:
        env = self.env_id.split("/")[-1]
        shape = self.shape or "-"
        learned = AGENT_KINDS[self.kind].learned if self.kind in AGENT_KINDS else False
        steps = f"_{self.timesteps}" if learned else ""
        return f"{self.agent}_{env}_{shape}_s{self.seed}{steps}".replace("+", "-").replace("/", "-")


def _limit_threads() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def compute_record(job: Job, out: str | os.PathLike) -> dict[str, Any]:
    """Fit/train ``job``'s agent and evaluate it; the record (``status`` ok or error), not stored."""
    _limit_threads()
    out = Path(out)
    record: dict[str, Any] = {"job": asdict(job), "job_id": job.job_id, "kind": job.kind}
    t0 = time.perf_counter()
    try:
        from rds_gym.bench.evaluate import evaluate_agent
        from rds_gym.protocol import PROTOCOLS

        protocol = PROTOCOLS[validation.choice("protocol", job.protocol, tuple(PROTOCOLS))]
        agent, train = AGENT_KINDS[job.kind].train(job, out)
        record.update(train)
        record["episodes"] = evaluate_agent(agent, job.env_id, job.shape, seed=job.seed, protocol=protocol)
        record["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - recorded, the bench goes on
        record["status"] = "error"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["wall_clock_s"] = time.perf_counter() - t0
    return record


def store_record(record: Mapping[str, Any], out: str | os.PathLike) -> Path:
    """Write ``record`` to ``out/runs/<job_id>.json`` atomically; :class:`StoreError` names the path."""
    path = Path(out) / "runs" / f"{record['job_id']}.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, json.dumps(record).encode())
    except ValueError as exc:  # not a regular file
        raise StoreError(errno.EEXIST, f"cannot store the run record: {exc}", str(path)) from None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise StoreError(exc.errno or errno.EIO, f"cannot store the run record: {reason}", str(path)) from exc
    return path


def run_job(job: Job, out: str | os.PathLike) -> dict[str, Any]:
    """Run ``job`` (fit/train + evaluate) and store its record in ``out/runs/<job_id>.json``."""
    record = compute_record(job, out)
    store_record(record, out)
    return record


# -- the store ---------------------------------------------------------------------------------------
_EPISODE_FIELDS: dict[str, tuple[type, ...]] = {
    "demo": (int,),
    "condition": (str,),
    "split": (str,),
    "success": (bool,),
    "sea": (int, float, type(None)),
    "final_distance": (int, float, type(None)),
}
_RUN_FIELDS: dict[str, tuple[type, ...]] = {
    "env_samples": (int,),
    "train_seconds": (int, float),
    "episodes": (list,),
    "curve": (list,),
}


def _typed(value: Any, types: tuple[type, ...]) -> bool:
    if isinstance(value, bool) and bool not in types:
        return False
    return isinstance(value, types)


def check_record(record: Any, stem: str | None = None) -> dict[str, Any]:
    """Validate a run record (schema; its job key is its file name ``stem``); raises :class:`RecordError`.

    A record's ``job`` must rebuild a :class:`Job` whose ``job_id`` is the record's ``job_id`` and the
    file's name, so a copied (``backup.json``) or edited record (another agent's name) is rejected
    rather than counted; a record that says ``ok`` must carry every field the summary reads.
    """
    if not isinstance(record, dict):
        raise RecordError(f"a run record is a JSON object, got {type(record).__name__}")
    job = record.get("job")
    if not isinstance(job, dict):
        raise RecordError("record has no 'job' object")
    spec = {
        "agent": (str,), "env_id": (str,), "shape": (str, type(None)), "seed": (int,), "timesteps": (int,),
        "protocol": (str,),
    }  # fmt: skip
    for key, types in spec.items():
        if not _typed(job.get(key), types):
            raise RecordError(f"record's job.{key} is missing or of the wrong type")
    for key in ("seed", "timesteps"):
        if not 0 <= job[key] < 2**63:
            raise RecordError(f"record's job.{key} is out of range")
    if set(job) != set(spec):
        raise RecordError(f"record's job has unexpected keys {sorted(set(job) - set(spec))}")
    job_id = Job(**job).job_id
    if record.get("job_id") != job_id:
        raise RecordError(f"record's job_id {record.get('job_id')!r} does not match its job ({job_id})")
    if stem is not None and stem != job_id:
        raise RecordError(f"record of job {job_id} stored as {stem}.json (a copy or a renamed file)")
    status = record.get("status")
    if status not in ("ok", "error"):
        raise RecordError(f"record's status must be 'ok' or 'error', got {status!r}"[:200])
    if record.get("kind") != kind_of(job["agent"]):
        raise RecordError(f"record's kind {record.get('kind')!r} is not {kind_of(job['agent'])!r}"[:200])
    if status == "error":
        return record
    for key, types in _RUN_FIELDS.items():
        if not _typed(record.get(key), types):
            raise RecordError(f"record marked ok has no valid {key!r}")
    if not record["episodes"]:
        raise RecordError("record marked ok has no episodes")
    for i, ep in enumerate(record["episodes"]):
        if not isinstance(ep, dict):
            raise RecordError(f"episode {i} is not an object")
        for key, types in _EPISODE_FIELDS.items():
            if not _typed(ep.get(key), types):
                raise RecordError(f"episode {i} has no valid {key!r}")
    return record


def _check_regular(path: Path) -> None:
    if path.is_symlink():  # a write would replace the link's target: refused before anything runs
        raise StoreError(
            errno.ELOOP, "a symbolic link; the bench never writes through a link it did not create", str(path)
        )
    try:
        validation.check_replaceable(path, "bench file")
    except FileNotFoundError:
        return  # nothing there (or no folder yet): nothing to refuse
    except validation.NotRegularFileError as exc:
        raise StoreError(errno.EINVAL, f"refusing it: {exc}", str(path)) from None
    except OSError as exc:
        raise StoreError(
            exc.errno or errno.EIO, f"cannot read the bench store: {exc.strerror}", str(path)
        ) from None


SUMMARY_FILES = ("episodes.csv", "summary.md", "curves.csv", "config.json")


def check_out_dir(out: str | os.PathLike) -> None:
    """Refuse (:class:`StoreError`) an output directory whose files or run records are not regular files.

    Run before any computation, so a FIFO or device never blocks the bench and never surfaces only
    after hours of runs.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StoreError(errno.ENOTDIR, "the bench output is not a directory", str(out))
    for name in SUMMARY_FILES:
        _check_regular(out / name)
    runs = out / "runs"
    if runs.exists() and not runs.is_dir():
        raise StoreError(errno.ENOTDIR, "the run store is not a directory", str(runs))
    if runs.is_dir():
        for path in sorted(runs.glob("*.json")):
            _check_regular(path)


def _read_record(path: Path) -> dict[str, Any]:
    """One record file, validated; raises :class:`RecordError` for anything unusable."""
    try:
        with validation.open_regular_file(path, "record", max_bytes=MAX_RECORD_BYTES) as fh:
            text = fh.read(MAX_RECORD_BYTES + 1).decode("utf-8")
        record = json.loads(text)
    except validation.ResourceLimitError as exc:
        raise RecordError(f"unreadable record: {exc.value} bytes (limit {MAX_RECORD_BYTES})") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise RecordError(f"unreadable record: {type(exc).__name__}: {str(exc)[:200]}") from None
    return check_record(record, path.stem)


def load_records(out: str | os.PathLike, bad: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Every valid job record under ``out/runs/``, sorted by file name.

    A record that cannot be used (unreadable, malformed, stored under another job's name, edited) is
    left out and described in ``bad`` (``{"file", "error"}`` each), if given; its job is recomputed.
    """
    records = []
    for path in sorted((Path(out) / "runs").glob("*.json")):
        try:
            records.append(_read_record(path))
        except RecordError as exc:
            if bad is not None:
                bad.append({"file": str(path), "error": str(exc)})
    return records


def _done(out: Path, bad: list[dict[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """job_id → job (as a dict) of every valid finished record."""
    return {r["job_id"]: r["job"] for r in load_records(out, bad) if r.get("status") == "ok"}


# -- Ray -----------------------------------------------------------------------------------------
RAY_AUTH_HINT = (
    "a cluster started by Ray 2.60's `ray start --head` enforces token authentication: set "
    "RAY_AUTH_MODE=token (the token is read from ~/.ray/auth_token) before running the bench"
)


def check_ray_address(address: str, timeout: float = 5.0) -> None:
    """Raise ``ConnectionError`` within ``timeout`` s unless a Ray GCS (gRPC) answers at ``host:port``.

    A TCP connection is not enough (any listener accepts one, and ``ray.init`` then retries for
    minutes): the server must also complete an HTTP/2 (gRPC) handshake.
    """
    if address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"Ray address must be host:port (or 'auto'), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ConnectionError(f"no Ray cluster answers at {address}: {exc}") from None
    if not _speaks_http2(host, int(port), timeout):
        raise ConnectionError(
            f"something listens at {address} but it is not a Ray cluster (no gRPC/HTTP-2 answer within "
            f"{timeout:g} s)"
        )


_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
"""The HTTP/2 client connection preface and an empty SETTINGS frame (RFC 9113 §3.4)."""


def _speaks_http2(host: str, port: int, timeout: float) -> bool:
    """Whether the server at ``host:port`` answers the HTTP/2 preface with a SETTINGS frame (as gRPC,
    and so Ray's GCS, does) within ``timeout`` seconds."""
    try:
        with socket.create_connection((host, port), timeout=timeout) as conn:
            conn.settimeout(timeout)
            conn.sendall(_HTTP2_PREFACE)
            deadline = time.monotonic() + timeout
            head = b""
            while len(head) < 9 and time.monotonic() < deadline:
                chunk = conn.recv(9 - len(head))
                if not chunk:
                    return False
                head += chunk
    except OSError:
        return False
    return len(head) == 9 and head[3] == 0x4  # frame type SETTINGS


def _ray_init(address: str | None, workers: int) -> None:
    import ray

    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        return
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError) as exc:
        hint = "" if os.environ.get("RAY_AUTH_MODE") == "token" else f"; {RAY_AUTH_HINT}"
        raise ConnectionError(f"cannot join the Ray cluster at {address}: {str(exc)[:200]}{hint}") from None


# -- running -----------------------------------------------------------------------------------------
def run_jobs(
    jobs: Iterable[Job],
    out: str | os.PathLike,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    resume: bool = True,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    compute: Callable[[Job, str], dict[str, Any]] = compute_record,
    bad: list[dict[str, Any]] | None = None,
    on_start: Callable[[list[Job]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` (skipping finished ones when ``resume``) on ``backend``; returns the new records.

    ``on_start(todo)`` is called once, before any job runs, with the jobs that will run, in the order
    they are handed out (the local backend gives each to the first free worker; the ETA of
    :mod:`rds_gym.bench.eta` schedules them the same way); ``progress(i, n, record)`` after each one.
    Each record is stored (:func:`store_record`) as soon as its job finishes. ``compute`` computes
    one record (default :func:`compute_record`; a picklable top-level function). Records that could
    not be used are described in ``bad`` and recomputed. On Ctrl-C (``KeyboardInterrupt``) no queued
    job starts, the workers are stopped and the exception propagates; a store that cannot be written
    raises :class:`StoreError` naming the file, after stopping the workers the same way.
    """
    validation.choice("backend", backend, ("local", "ray"))
    workers = validation.positive_int("workers", workers)
    out = Path(out)
    check_out_dir(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(
            exc.errno or errno.EIO, f"cannot create the bench output: {exc.strerror}", str(out)
        ) from None
    done = _done(out, bad) if resume else {}
    # A record counts for a job only if it ran that very job (same protocol, budget, seed, ...).
    todo = [j for j in jobs if done.get(j.job_id) != asdict(j)]
    records: list[dict[str, Any]] = []

    def report(rec: dict[str, Any]) -> None:
        store_record(rec, out)
        records.append(rec)
        if progress is not None:
            progress(len(records), len(todo), rec)

    if on_start is not None:
        on_start(todo)
    if not todo:
        return records
    if backend == "local":
        if workers == 1:
            for job in todo:
                report(compute(job, str(out)))
            return records
        run_in_workers(todo, compute, (str(out),), workers, lambda _, rec: report(rec))
        return records
    try:
        import ray
    except ImportError:
        raise ImportError("the ray backend needs Ray: pip install -c constraints.txt 'ray==2.60'") from None
    if address is not None:
        check_ray_address(address)
    started = not ray.is_initialized()
    if started:
        _ray_init(address, workers)
    refs: list[Any] = []
    try:
        remote = ray.remote(num_cpus=1)(compute)
        refs = [remote.remote(job, str(out.resolve())) for job in todo]
        while refs:
            ready, refs = ray.wait(refs, num_returns=1)
            report(ray.get(ready[0]))
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
    return records
