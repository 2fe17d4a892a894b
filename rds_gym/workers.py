"""Worker processes for jobs (the bench's local backend, the experiments' shapes): one pipe per worker,
and no thread in the coordinator.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: its manager and queue-feeder threads live
in the coordinating process, a worker terminated in the middle of writing a result leaves them
blocked on half a message, and the interpreter joins them at exit, so a Ctrl-C could hang the bench
(a loaded CI machine saw the bench not exit within 90 s). Here the coordinator's main thread, where Ctrl-C
lands, waits on the pipes and the processes' sentinels itself; to stop, it terminates the workers
and closes the pipes, and nothing is left to join.

Workers ignore Ctrl-C (the coordinator handles it) and die with the coordinator
(``PR_SET_PDEATHSIG`` on Linux, and a thread watching the parent everywhere).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing import get_context
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_ready
from typing import Any

__all__ = ["WorkerError", "run_in_workers"]

_PR_SET_PDEATHSIG = 1
_STOP_GRACE_S = 3.0  # SIGTERM, then SIGKILL after this long


class WorkerError(RuntimeError):
    """A worker process died (or could not send its result) while computing a job."""


def _worker_init(parent: int) -> None:
    """Ignore Ctrl-C and die with the coordinator ``parent``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="rds-gym-parent-watch", daemon=True).start()


def _worker_main(
    conn: Connection,
    parent: int,
    compute: Callable[..., Any],
    args: tuple,
    initializer: Callable[[], None] | None,
) -> None:
    """A worker's loop: receive a job, send ``("ok", result)`` or ``("error", exception, traceback)``;
    ``None`` (or a closed pipe) ends it."""
    _worker_init(parent)
    if initializer is not None:
        initializer()
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            msg: tuple = ("ok", compute(job, *args))
        except Exception as exc:  # re-raised by the coordinator
            msg = ("error", exc, traceback.format_exc())
        try:
            conn.send(msg)
        except Exception as exc:  # an unpicklable result or exception: say so instead
            conn.send(("error", WorkerError(f"cannot send the result of {job!r}: {exc}"), ""))


def _died(proc: Any, job: Any) -> WorkerError:
    proc.join(_STOP_GRACE_S)  # reap it, for its exit code
    return WorkerError(f"a worker died (exit code {proc.exitcode}) while computing {job!r}")


def _stop(procs: list, conns: list[Connection]) -> None:
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + _STOP_GRACE_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)
    for c in conns:
        c.close()


def run_in_workers(
    jobs: Sequence[Any],
    compute: Callable[..., Any],
    args: tuple = (),
    workers: int = 2,
    report: Callable[[int, Any], None] = lambda index, result: None,
    initializer: Callable[[], None] | None = None,
) -> None:
    """``report(i, compute(jobs[i], *args))`` for every job, in ``workers`` spawned processes, in the
    order the jobs finish; each worker first calls ``initializer()``.

    ``compute`` (and ``initializer``) must be module-level functions (they are pickled). An exception
    raised by ``compute``, by ``report`` or by Ctrl-C (``KeyboardInterrupt``) stops the workers (the
    jobs under way are lost) and propagates; a worker that dies mid-job
    raises :class:`WorkerError` naming the job.
    """
    if not jobs:
        return
    ctx = get_context("spawn")
    procs: list = []
    conns: list[Connection] = []
    try:
        for _ in range(min(workers, len(jobs))):
            mine, theirs = ctx.Pipe()
            proc = ctx.Process(target=_worker_main, args=(theirs, os.getpid(), compute, args, initializer))
            proc.start()
            theirs.close()
            procs.append(proc)
            conns.append(mine)
        queue = iter(enumerate(jobs))
        busy: dict[int, tuple[int, Any]] = {}  # worker -> (job index, job) it computes

        def feed(i: int) -> None:
            nxt = next(queue, None)
            conns[i].send(None if nxt is None else nxt[1])
            if nxt is not None:
                busy[i] = nxt

        for i in range(len(procs)):
            feed(i)
        while busy:
            watched = [conns[i] for i in busy] + [procs[i].sentinel for i in busy]
            ready = wait_ready(watched)
            for i in list(busy):
                if conns[i] in ready or conns[i].poll():
                    try:
                        msg = conns[i].recv()
                    except (EOFError, OSError):
                        raise _died(procs[i], busy[i][1]) from None
                    index, _ = busy.pop(i)
                    if msg[0] == "error":
                        if msg[2]:  # the worker's traceback, which pickling the exception drops
                            msg[1].add_note(f"in the worker:\n{msg[2]}")
                        raise msg[1]
                    report(index, msg[1])
                    feed(i)
                elif procs[i].sentinel in ready:
                    raise _died(procs[i], busy[i][1])
        for p in procs:
            p.join(_STOP_GRACE_S)
    finally:
        _stop(procs, conns)
