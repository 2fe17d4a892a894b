"""``rds-gym teach --web``: a person as the teacher, at a local web page.

The page (served by Flask on ``127.0.0.1``) draws the shape's demonstrations and the arm's path as the
episode runs in the server's PyBullet environment; the person draws a correction stroke where the arm
goes wrong, the stroke becomes a correction through the simulated teacher's path
(:func:`rds_gym.teach.correction.correction_from_path`, then ``Learner.update``), the learner's policy
is saved (``OUT/agent.npz``, atomically), and the arm runs again. See :mod:`.session` for what a
stroke may be and :mod:`.app` for the routes. Needs the ``web`` extra (``pip install 'rds-gym[web]'``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_OUT", "DEFAULT_PORT", "add_web_arguments", "run_web", "serve"]

DEFAULT_PORT = 8765
DEFAULT_OUT = Path("runs/teach-web")
"""Where a session is saved without ``--out`` (``runs/`` is not committed)."""
HOST = "127.0.0.1"
"""The page is bound to this machine only: it has no authentication."""


def add_web_arguments(parser: argparse.ArgumentParser) -> None:
    """The web teacher's options on ``rds-gym teach`` (``--shape``, ``--learner``, ``--out`` and
    ``--seed`` are the teach command's own)."""
    g = parser.add_argument_group("a person as the teacher (--web)")
    g.add_argument("--web", action="store_true", help="serve a local page where you draw the corrections")
    g.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port on {HOST} (default {DEFAULT_PORT})")
    g.add_argument(
        "--pace",
        type=float,
        default=1.0,
        help="episode speed as the page shows it (1 = real time, 0 = as fast as it runs)",
    )
    g.add_argument(
        "--start",
        type=int,
        help="demonstration whose start the episodes use (default the first held-out one)",
    )


def run_web(args: argparse.Namespace) -> int:
    """``rds-gym teach --web``: check the options, build the session, serve until interrupted."""
    from rds_gym.validation import UsageError

    port = int(args.port)
    if not 0 <= port <= 65535:
        raise UsageError(f"--port must be in 0..65535, got {port}")
    pace = float(getattr(args, "pace", 1.0))
    if not (pace >= 0 and pace != float("inf")):
        raise UsageError(f"--pace must be a finite number >= 0, got {pace}")
    out = Path(getattr(args, "out", None) or DEFAULT_OUT)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a directory")
    shape = getattr(args, "shape", None) or "GShape"
    learner = getattr(args, "learner", None) or "Linear+RDS"
    if isinstance(learner, list):  # a teach command that takes several learners: the page teaches one
        if len(learner) != 1:
            raise UsageError(f"--web teaches one learner at a time, got {', '.join(learner)}")
        learner = learner[0]
    return serve(
        out=out,
        shape=shape,
        learner=learner,
        port=port,
        seed=int(getattr(args, "seed", 0) or 0),
        start=getattr(args, "start", None),
        pace=pace,
    )


def serve(out: Path, port: int = DEFAULT_PORT, **session: Any) -> int:
    """Serve a :class:`~.session.WebTeacher` session on ``127.0.0.1:port`` until Ctrl-C."""
    try:
        from werkzeug.serving import make_server

        from rds_gym.teach.web.app import QuietHandler, create_app
    except ImportError as exc:
        raise ImportError(f"rds-gym teach --web needs Flask: pip install 'rds-gym[web]' ({exc})") from None
    import signal
    import threading

    from rds_gym.teach.web.session import WebTeacher

    if threading.current_thread() is threading.main_thread():  # SIGTERM stops it as Ctrl-C does

        def _stop(signum: int, frame: Any) -> None:
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, _stop)
    print(f"fitting {session.get('learner')} on {session.get('shape')} …", flush=True)
    teacher = WebTeacher(out, **session)
    try:
        server = make_server(HOST, port, create_app(teacher), threaded=True, request_handler=QuietHandler)
        print(
            f"rds-gym teach --web: open http://{HOST}:{server.server_port}/ (Ctrl-C to stop); "
            f"the agent is saved to {teacher.agent_path} after every correction",
            flush=True,
        )
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            pass
        finally:
            server.server_close()
    finally:
        teacher.close()
    print(f"{len(teacher.corrections)} correction(s); the agent is in {teacher.agent_path}")
    return 0
