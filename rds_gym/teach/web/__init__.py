"""``rds-gym teach --web``: a person as the teacher, at a local web page.

The page (served by Flask on ``127.0.0.1``) draws the shape's demonstrations and the arm's path as the
episode runs in the server's PyBullet environment; the person draws a correction stroke where the arm
goes wrong, the stroke becomes a correction through the simulated teacher's path
(:func:`rds_gym.teach.correction.correction_from_path`, then ``Learner.update``), the learner's policy
is saved (``OUT/web/agent.npz``, atomically), and the arm runs again. See :mod:`.session` for what a
stroke may be and :mod:`.app` for the routes. Needs the ``web`` extra (``pip install 'rds-gym[web]'``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULT_LEARNER",
    "DEFAULT_PORT",
    "DEFAULT_SHAPE",
    "WEB_DIR",
    "add_web_arguments",
    "run_web",
    "serve",
]

DEFAULT_PORT = 8765
DEFAULT_SHAPE = "GShape"
DEFAULT_LEARNER = "Linear+RDS"
WEB_DIR = "web"
"""A web session is saved in ``OUT/web/`` (``OUT``: the teach command's ``--out``, default
``results/teach``; ``results/teach/web/`` is not committed)."""
HOST = "127.0.0.1"
"""The page is bound to this machine only: it has no authentication."""


def add_web_arguments(parser: argparse.ArgumentParser) -> None:
    """The web teacher's options on ``rds-gym teach``: one shape, one learner, one seed (the grid's
    ``--shapes``, ``--learners``, ``--seeds`` are the simulated teacher's), the port, the pace, the start;
    ``--out`` is the teach command's own."""
    from rds_gym.teach.learners import STROKE_LEARNERS

    g = parser.add_argument_group("a person as the teacher (--web)")
    g.add_argument("--web", action="store_true", help="serve a local page where you draw the corrections")
    g.add_argument("--shape", help=f"with --web: the LASA shape (default {DEFAULT_SHAPE})")
    g.add_argument(
        "--learner", choices=STROKE_LEARNERS, help=f"with --web: the learner (default {DEFAULT_LEARNER})"
    )
    g.add_argument(
        "--seed", type=int, default=0, help="with --web: the learner's and the episodes' seed (default 0)"
    )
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
    """``rds-gym teach --web``: check the options, build the session in ``OUT/web/``, serve until
    interrupted."""
    from rds_gym.validation import UsageError

    port = int(args.port)
    if not 0 <= port <= 65535:
        raise UsageError(f"--port must be in 0..65535, got {port}")
    pace = float(args.pace)
    if not (pace >= 0 and pace != float("inf")):
        raise UsageError(f"--pace must be a finite number >= 0, got {pace}")
    root = Path(args.out)
    for d in (root, root / WEB_DIR):
        if d.exists() and not d.is_dir():
            raise UsageError(f"--out: {d} exists and is not a directory; nothing was run")
    return serve(
        out=root / WEB_DIR,
        shape=args.shape or DEFAULT_SHAPE,
        learner=args.learner or DEFAULT_LEARNER,
        port=port,
        seed=int(args.seed),
        start=args.start,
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
    if teacher.corrections:
        print(f"resumed the session in {out}: {len(teacher.corrections)} correction(s) replayed", flush=True)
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
