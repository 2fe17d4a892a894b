"""The web teacher's Flask application: the page, its static files and a small JSON API.

Routes (every answer but the page and its files is JSON; an error is ``{"error": message}``):

- ``GET /``: the page (``static/index.html``); ``GET /static/<file>``: its script and style;
- ``GET /api/demonstrations``: the shape's demonstrations in mm (drawn once);
- ``GET /api/state``: the session (:meth:`~rds_gym.teach.web.session.WebTeacher.state`), polled
  while an episode runs;
- ``POST /api/stroke`` ``{"points": [[x, y], ...], "dt": s}``: a correction stroke (mm, sampled every
  ``dt`` s); 200 when learned, 400 when refused, 413 when too large, 429 when too many;
- ``POST /api/run`` ``{"demo": i}``: a new episode from demonstration ``i``'s start.

Requests that change anything must be ``application/json`` (a form another site posts cross-origin is
refused: the browser has to ask first, and this server never allows it), and ``TRUSTED_HOSTS`` limits
the ``Host`` header to this machine's names (no DNS rebinding).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flask import Flask, jsonify, request, send_from_directory
from werkzeug.exceptions import HTTPException
from werkzeug.serving import WSGIRequestHandler

from rds_gym.teach.web.session import StrokeRejected, WebTeacher, check_fields

__all__ = ["STATIC", "QuietHandler", "create_app"]

STATIC = Path(__file__).with_name("static")
LOCAL_HOSTS = ["127.0.0.1", "localhost", "[::1]"]


def create_app(teacher: WebTeacher) -> Flask:
    """The application serving ``teacher``'s session."""
    app = Flask(__name__, static_folder=str(STATIC), static_url_path="/static")
    app.config["MAX_CONTENT_LENGTH"] = teacher.limits.max_body
    app.config["TRUSTED_HOSTS"] = LOCAL_HOSTS
    app.json.sort_keys = False  # type: ignore[attr-defined]

    def refuse(message: str, status: int) -> Any:
        return jsonify({"error": message}), status

    def json_body() -> Any:
        if not request.is_json:
            raise StrokeRejected("send JSON (Content-Type: application/json)", status=415)
        body = request.get_json(silent=True)
        if body is None:
            raise StrokeRejected("the request body is not valid JSON")
        return body

    @app.errorhandler(StrokeRejected)
    def _rejected(exc: StrokeRejected) -> Any:
        return refuse(str(exc), exc.status)

    @app.errorhandler(HTTPException)
    def _http(exc: HTTPException) -> Any:
        if exc.code == 413:
            teacher.note_refused()
            return refuse(
                f"the stroke is too large: requests are limited to {teacher.limits.max_body // 1024} KiB; "
                "nothing was learned from it",
                413,
            )
        return refuse(f"{exc.name}: {exc.description}", exc.code or 500)

    @app.get("/")
    def _index() -> Any:
        return send_from_directory(STATIC, "index.html")

    @app.get("/favicon.ico")
    def _favicon() -> Any:
        return "", 204

    @app.get("/api/demonstrations")
    def _demonstrations() -> Any:
        return jsonify(teacher.demonstrations())

    @app.get("/api/state")
    def _state() -> Any:
        return jsonify(teacher.state())

    @app.post("/api/stroke")
    def _stroke() -> Any:
        teacher.check_rate()  # counted before the body is read: a flood costs nothing to refuse
        try:
            body = json_body()
        except StrokeRejected:
            teacher.note_refused()
            raise
        return jsonify(teacher.submit_stroke(body))

    @app.post("/api/run")
    def _run() -> Any:
        body = json_body()
        if not isinstance(body, dict):
            raise StrokeRejected('send {"demo": i}')
        check_fields(body, ("demo",))
        demo = teacher.run(body.get("demo", teacher.start))
        return jsonify({"ok": True, "start": demo})

    @app.after_request
    def _headers(response: Any) -> Any:
        response.headers["Cache-Control"] = "no-store"
        response.headers["X-Content-Type-Options"] = "nosniff"
        response.headers["Content-Security-Policy"] = "default-src 'self'; img-src 'self' data:"
        return response

    return app


class QuietHandler(WSGIRequestHandler):
    """Werkzeug's request handler without a log line for each answered poll of ``/api/state``."""

    def log_request(self, code: int | str = "-", size: int | str = "-") -> None:
        if self.path.startswith("/api/state") and str(code) == "200":
            return
        super().log_request(code, size)
