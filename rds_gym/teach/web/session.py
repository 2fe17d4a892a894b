"""The web teacher's session: one environment, one learner, the person's strokes, the saved agent.

:class:`WebTeacher` owns an ``rds_gym/LasaDraw-v0`` environment (PyBullet ``DIRECT``, on the server)
and a learner (:func:`rds_gym.teach.learners.make_learner`; default ``Linear+RDS``). A runner thread
plays episodes of the learner's policy from a chosen start, recording the arm's path step by step so a
page can draw it while it runs (:meth:`WebTeacher.state`). A stroke the person draws arrives as
millimetre points sampled every ``dt`` seconds (:meth:`WebTeacher.submit_stroke`); it becomes a
correction exactly as the simulated teacher's take-over segments do,
:func:`rds_gym.teach.correction.correction_from_path` then ``Learner.update``, and the next episode
starts from the same start with the updated policy.

What a stroke cannot do. The client sends numbers only (points, their period, a start index); the
learner, the shape, the output directory and every limit are the server's, set when it starts. A
rejected stroke raises :class:`StrokeRejected` (an HTTP status and a message for the page) before the
learner is touched: malformed JSON, anything but finite numbers, one point, points outside the
workspace, too many points, a period out of range, a flood (more than ``max_strokes`` strokes in
``window`` seconds, or a stroke while another correction is being learned). ``Learner.update`` is all
or nothing, and the agent file is written only after an update succeeded, atomically
(:func:`rds_gym.persistence.save`): a stroke that fails leaves the learner and the file as they were.
"""

from __future__ import annotations

import collections
import hashlib
import json
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics, persistence, validation

__all__ = [
    "AGENT_FILE",
    "CORRECTIONS_FILE",
    "DEFAULT_LEARNER",
    "ENV_ID",
    "Limits",
    "StrokeRejected",
    "WebTeacher",
]

ENV_ID = "rds_gym/LasaDraw-v0"
"""The web teacher's environment: a stroke is drawn in the shape's plane, in dataset millimetres."""
DEFAULT_LEARNER = "Linear+RDS"
AGENT_FILE = "agent.npz"
"""The learner's policy, saved after every successful update (the project's model format; the ``bc``
learner's agent is a directory, ``agent/``)."""
CORRECTIONS_FILE = "corrections.json"
"""Every accepted stroke (points in mm, its period), in order: the session's teaching, replayable."""
HISTORY = 12
"""Episodes the state keeps (the page draws the newest and the last one before the latest update)."""


class StrokeRejected(ValueError):
    """A stroke (or a request) the server refused; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = int(status)


@dataclass(frozen=True)
class Limits:
    """What one client may send.

    Attributes
    ----------
    max_strokes, window : at most ``max_strokes`` strokes (accepted or not) in any ``window`` seconds;
        one more is refused with status 429 before it is read.
    min_dt, max_dt : the range of a stroke's sampling period in seconds.
    max_body : the largest request body in bytes (a larger one is refused with 413 unread).
    """

    max_strokes: int = 10
    window: float = 10.0
    min_dt: float = 0.005
    max_dt: float = 1.0
    max_body: int = 256 * 1024

    def __post_init__(self) -> None:
        validation.positive_int("max_strokes", self.max_strokes)
        validation.positive("window", self.window)
        validation.positive("min_dt", self.min_dt)
        validation.positive("max_dt", self.max_dt)
        validation.positive_int("max_body", self.max_body)
        if self.min_dt > self.max_dt:
            raise ValueError(f"min_dt {self.min_dt} > max_dt {self.max_dt}")


@dataclass
class _Episode:
    id: int
    demo: int
    version: int
    """How many updates the learner had when the episode started."""
    path: list[list[float]]
    done: bool = False
    status: str = "running"
    """``running``, ``success``, ``time limit``, ``stopped`` (a newer episode replaced it) or ``error``."""
    sea: float | None = None

    def as_json(self, points: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "id": self.id,
            "demo": self.demo,
            "version": self.version,
            "done": self.done,
            "status": self.status,
            "sea": self.sea,
            "n_points": len(self.path),
        }
        if points:
            out["path"] = self.path
        return out


def check_fields(payload: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    """Refuse fields other than ``allowed``: a client names no learner, file or module."""
    unknown = sorted(str(k) for k in payload if k not in allowed)
    if unknown:
        raise StrokeRejected(
            f"unknown field(s) {', '.join(repr(k[:40]) for k in unknown[:5])}: send only {', '.join(allowed)}"
        )


def _points(payload: Mapping[str, Any], dim: int) -> np.ndarray:
    """The stroke's ``points``: a list of ``dim`` numbers each; ``null`` (a NaN as JSON sends it) reads as
    NaN, so the correction's own check names it; anything else that is not a number is refused here."""
    raw = payload.get("points")
    if not isinstance(raw, list):
        raise StrokeRejected(
            f"the stroke must have 'points', a list of [x, y] pairs in mm; got {type(raw).__name__}"
        )
    out = np.empty((len(raw), dim))
    for i, p in enumerate(raw):
        if not isinstance(p, list) or len(p) != dim:
            raise StrokeRejected(f"stroke point {i} must be a pair [x, y] of numbers (mm), got {p!r:.60}")
        for j, v in enumerate(p):
            if v is None:
                out[i, j] = math.nan
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                out[i, j] = float(v)
            else:
                raise StrokeRejected(f"stroke point {i} must hold numbers (mm), got {v!r:.60}")
    return out


def _period(payload: Mapping[str, Any], limits: Limits) -> float:
    dt = payload.get("dt")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt):
        raise StrokeRejected(f"the stroke must have 'dt', its sampling period in seconds; got {dt!r:.60}")
    if not limits.min_dt <= dt <= limits.max_dt:
        raise StrokeRejected(
            f"the stroke's sampling period dt={dt:g} s is outside [{limits.min_dt:g}, {limits.max_dt:g}] s"
        )
    return float(dt)


def _record_json(record: Any) -> dict[str, Any]:
    """An update record as JSON-able numbers and strings (what the page shows of it)."""
    data = asdict(record) if is_dataclass(record) and not isinstance(record, type) else dict(vars(record))
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, (bool, str)) or v is None:
            out[k] = v
        elif isinstance(v, (int, float, np.integer, np.floating)):
            f = float(v)
            out[k] = (int(v) if isinstance(v, (int, np.integer)) else f) if math.isfinite(f) else None
    return out


def saved_sha256(path: Path) -> str | None:
    """SHA-256 of a saved agent: the file's bytes, or a directory's files (names and bytes, sorted);
    ``None`` if nothing is there."""
    if path.is_file():
        return hashlib.sha256(path.read_bytes()).hexdigest()
    if path.is_dir():
        h = hashlib.sha256()
        for f in sorted(p for p in path.iterdir() if p.is_file()):
            h.update(f.name.encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
        return h.hexdigest()
    return None


class WebTeacher:
    """A teaching session for one person at a page (see the module's docstring).

    Parameters
    ----------
    out : directory for :data:`AGENT_FILE` and :data:`CORRECTIONS_FILE` (made if missing).
    shape : the LASA shape.
    learner : a name in :data:`rds_gym.teach.learners.STROKE_LEARNERS` (what a stroke can teach).
    seed : the learner's seed and the episodes' reset seed.
    start : the demonstration whose start the episodes use until the page picks another (default the
        first held-out one).
    pace : real-time factor of the episodes as the page sees them (1 = the arm's own speed, 0 = as fast
        as the simulation runs).
    limits : what one client may send (:class:`Limits`).
    learner_opts : settings passed to ``make_learner`` (e.g. ``optimize_hyperparameters=False``).
    clock : the time source of the rate limit (tests pass their own).
    """

    def __init__(
        self,
        out: str | Path,
        shape: str = "GShape",
        learner: str = DEFAULT_LEARNER,
        seed: int = 0,
        start: int | None = None,
        pace: float = 1.0,
        limits: Limits | None = None,
        learner_opts: Mapping[str, Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        import gymnasium as gym

        from rds_gym.agents.episodes import train_demos
        from rds_gym.envs import task_spec
        from rds_gym.teach.learners import STROKE_LEARNERS, make_learner

        self.learner_name = validation.choice("learner", learner, tuple(STROKE_LEARNERS))
        self.seed = validation.non_negative_int("seed", seed)
        pace = float(pace)
        if not (math.isfinite(pace) and pace >= 0):
            raise ValueError(f"pace must be a finite number >= 0, got {pace!r}")
        self.pace = pace
        self.limits = limits or Limits()
        self._clock = clock
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.corrections_path = self.out / CORRECTIONS_FILE
        self.learner = make_learner(self.learner_name, ENV_ID, shape, self.seed, **dict(learner_opts or {}))
        # A DS agent is one file in the model format; a learned agent (bc) its directory of files.
        self.agent_path = self.out / (AGENT_FILE if hasattr(self.learner.policy(), "get_state") else "agent")
        self.env = gym.make(ENV_ID, **self.learner.env_kwargs())  # the environment its policy acts in
        self.spec = task_spec(self.env)
        self.shape = self.spec.shape
        self._seen = train_demos(self.spec)
        n = len(self.spec.references)
        if start is None:
            start = next((i for i in range(n) if i not in self._seen), 0)
        self.start = self._start_index(start)
        self.version = 0
        self.corrections: list[dict[str, Any]] = []
        self.last_update: dict[str, Any] | None = None
        self.saved_sha256: str | None = None
        self.save_error: str | None = None
        self.n_rejected = 0
        self._learner_opts = {str(k): v for k, v in dict(learner_opts or {}).items()}
        self._resume()  # a session saved in out/ goes on where it stopped
        self._save()  # the starting agent, so the file always holds the newest good one

        self._lock = threading.Lock()  # the episodes, the counters, the version
        self._update_lock = threading.Lock()  # one correction at a time
        self._strokes: collections.deque[float] = collections.deque()
        self._episodes: collections.deque[_Episode] = collections.deque(maxlen=HISTORY)
        self._next_id = 0
        self._wake = threading.Event()
        self._restart = threading.Event()
        self._closed = threading.Event()
        self._queued: int | None = None
        self._runner = threading.Thread(target=self._run, name="rds-gym-web-episodes", daemon=True)
        self._runner.start()
        self.run(self.start)

    # -- the page's requests -----------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything the page draws: the workspace, the demonstrations, the recent episodes (newest
        last, with their paths), the learner's training-set size, corrections and the saved file's hash."""
        with self._lock:
            episodes = [e.as_json() for e in self._episodes]
            n_train = self.learner.dataset_size()
        return {
            "env_id": ENV_ID,
            "shape": self.shape,
            "learner": self.learner_name,
            "units": self.spec.units,
            "control_dt": self.spec.control_dt,
            "workspace": np.asarray(self.spec.position_bounds).tolist(),
            "goal": np.asarray(self.spec.goal).tolist(),
            "start": self.start,
            "starts": np.asarray(self.spec.starts).round(3).tolist(),
            "seen": list(self._seen),
            "version": self.version,
            "dataset_size": n_train,
            "n_corrections": len(self.corrections),
            "n_rejected": self.n_rejected,
            "last_update": self.last_update,
            "saved_sha256": self.saved_sha256,
            "save_error": self.save_error,
            "episodes": episodes,
            "limits": asdict(self.limits),
        }

    def demonstrations(self) -> list[dict[str, Any]]:
        """The shape's demonstrations (mm), thinned to 200 points each, and whether the learner saw them."""
        out = []
        for i, d in enumerate(self.spec.demonstrations):
            idx = np.unique(np.linspace(0, d.n_samples - 1, min(200, d.n_samples)).round().astype(int))
            out.append({"index": i, "seen": i in self._seen, "pos": d.pos[idx].round(3).tolist()})
        return out

    def check_rate(self) -> None:
        """Count one stroke against the rate limit; :class:`StrokeRejected` (429) past it."""
        now = self._clock()
        with self._lock:
            while self._strokes and now - self._strokes[0] > self.limits.window:
                self._strokes.popleft()
            if len(self._strokes) >= self.limits.max_strokes:
                wait = self.limits.window - (now - self._strokes[0])
                self.n_rejected += 1
                raise StrokeRejected(
                    f"too many strokes: at most {self.limits.max_strokes} in {self.limits.window:g} s; "
                    f"wait {max(wait, 0.1):.1f} s. Nothing was learned from this one.",
                    status=429,
                )
            self._strokes.append(now)

    def note_refused(self) -> None:
        """Count a stroke refused before :meth:`submit_stroke` saw it (not JSON, too large)."""
        with self._lock:
            self.n_rejected += 1

    def submit_stroke(self, payload: Any) -> dict[str, Any]:
        """Learn one stroke (already counted by :meth:`check_rate`): the correction, the update, the
        save, then a new episode from the current start. Returns what the page reports."""
        from rds_gym.teach.correction import CorrectionError, correction_from_path

        try:
            if not isinstance(payload, dict):
                raise StrokeRejected('the stroke must be a JSON object {"points": [[x, y], ...], "dt": s}')
            check_fields(payload, ("points", "dt"))
            pos = _points(payload, int(self.spec.dim))
            dt = _period(payload, self.limits)
            try:
                segment = correction_from_path(pos, dt, self.spec)
            except CorrectionError as exc:
                raise StrokeRejected(f"stroke refused: {exc}") from None
            if not self._update_lock.acquire(blocking=False):
                raise StrokeRejected(
                    "busy: the previous correction is still being learned; nothing was learned from this "
                    "stroke",
                    status=429,
                )
        except StrokeRejected:
            with self._lock:
                self.n_rejected += 1
            raise
        try:
            t0 = time.perf_counter()
            # No other lock while the learner updates (a refit can take seconds): the page keeps polling
            # and the running episode keeps its policy, which an update replaces and never changes.
            before = self.learner.dataset_size()
            try:
                record = self.learner.update([segment])
            except (ValueError, TypeError, ArithmeticError, np.linalg.LinAlgError) as exc:
                with self._lock:
                    self.n_rejected += 1
                raise StrokeRejected(f"the learner refused the correction (nothing changed): {exc}") from None
            after = self.learner.dataset_size()
            with self._lock:
                self.version += 1
            self.corrections.append(
                {"points": np.asarray(segment.pos).tolist(), "dt": dt, "version": self.version}
            )
            self._save()
            self.last_update = {
                "version": self.version,
                "seconds": time.perf_counter() - t0,
                "n_points": int(segment.n_samples),
                "dataset_before": before,
                "dataset_after": after,
                "record": _record_json(record),
            }
        finally:
            self._update_lock.release()
        self.run(self.start)
        return {
            "ok": True,
            "message": self._learned_message(),
            "update": self.last_update,
            "saved_sha256": self.saved_sha256,
            "save_error": self.save_error,
        }

    def run(self, demo: Any = None) -> int:
        """Start a new episode from demonstration ``demo``'s start (default the current one), stopping
        the one running; returns the start used."""
        if demo is not None:
            self.start = self._start_index(demo)
        with self._lock:
            self._queued = self.start
        self._restart.set()
        self._wake.set()
        return self.start

    def wait_idle(self, timeout: float = 60.0) -> dict[str, Any]:
        """Block until no episode is running or queued (tests, the screenshot); returns the newest episode."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if self._queued is None and self._episodes and self._episodes[-1].done:
                    return self._episodes[-1].as_json()
            time.sleep(0.01)
        raise TimeoutError(f"no episode finished within {timeout} s")

    def close(self) -> None:
        self._closed.set()
        self._restart.set()
        self._wake.set()
        self._runner.join(timeout=10)
        self.env.close()

    # -- inside ------------------------------------------------------------------------------------
    def _start_index(self, demo: Any) -> int:
        n = len(self.spec.references)
        if isinstance(demo, bool) or not isinstance(demo, (int, np.integer)) or not 0 <= demo < n:
            raise StrokeRejected(f"start must be a demonstration index 0..{n - 1}, got {demo!r:.40}")
        return int(demo)

    def _learned_message(self) -> str:
        u = self.last_update or {}
        size = ""
        if u.get("dataset_after") is not None:
            size = f"; training set {u['dataset_before']} → {u['dataset_after']}"
        saved = (
            f"; saved to {self.agent_path.name}"
            if self.save_error is None
            else f"; NOT saved ({self.save_error}): {self.agent_path.name} keeps the previous agent"
        )
        head = f"correction {self.version} learned ({u.get('n_points')} points)"
        return f"{head}{size}{saved}; running the new path"

    def _session_key(self) -> dict[str, Any]:
        return {
            "env_id": ENV_ID,
            "shape": self.shape,
            "learner": self.learner_name,
            "seed": self.seed,
            "learner_opts": self._learner_opts,
        }

    def _resume(self) -> None:
        """Replay the corrections ``out/`` holds (same shape, learner, seed and settings), through the
        same path as a new stroke; another session's file is refused (``ValueError``), never replaced."""
        from rds_gym.teach.correction import correction_from_path

        if not self.corrections_path.exists():
            return
        body = validation.read_json_file(self.corrections_path, "web teaching session", max_bytes=64 << 20)
        key = self._session_key()
        found = {k: body.get(k) for k in key} if isinstance(body, dict) else None
        if found != json.loads(json.dumps(key)):
            raise ValueError(
                f"{self.corrections_path} holds another session ({found}), not {key}: pass another --out "
                "to start a new one (or remove that file)"
            )
        corrections = body.get("corrections")
        if not isinstance(corrections, list):
            raise ValueError(f"{self.corrections_path}: 'corrections' must be a list")
        for i, c in enumerate(corrections):
            try:
                segment = correction_from_path(c["points"], c["dt"], self.spec)
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(
                    f"{self.corrections_path}: correction {i} cannot be replayed: {exc}"
                ) from None
            self.learner.update([segment])
            self.version += 1
            self.corrections.append({"points": c["points"], "dt": float(c["dt"]), "version": self.version})

    def _save(self) -> None:
        """Write the corrections, then the policy, each atomically: a file that cannot be written stays
        as it was. The corrections come first: they are what a new server replays (:meth:`_resume`), so
        a correction whose agent could not be saved is not lost."""
        policy = self.learner.policy()
        try:
            body = {**self._session_key(), "corrections": self.corrections}
            persistence.atomic_write_bytes(self.corrections_path, json.dumps(body).encode())
            policy.save(self.agent_path)  # DSAgent: persistence.save; LearnedAgent: files.write_files
        except (OSError, TypeError, ValueError) as exc:
            self.save_error = str(exc)
            return
        self.save_error = None
        self.saved_sha256 = saved_sha256(self.agent_path)

    def _run(self) -> None:
        while not self._closed.is_set():
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                demo, self._queued = self._queued, None
            if demo is None or self._closed.is_set():
                continue
            self._restart.clear()
            self._episode(demo)

    def _episode(self, demo: int) -> None:
        with self._lock:
            ep = _Episode(id=self._next_id, demo=demo, version=self.version, path=[])
            self._next_id += 1
            self._episodes.append(ep)
            policy = self.learner.policy()
        try:
            obs, _ = self.env.reset(seed=self.seed, options={"demo": demo})
            with self._lock:
                ep.path.append(self.spec.position(obs).round(3).tolist())
            state, start = None, np.ones(1, dtype=bool)
            info: dict[str, Any] = {}
            t_next = time.monotonic()
            while True:
                if self._restart.is_set() or self._closed.is_set():
                    with self._lock:
                        ep.done, ep.status = True, "stopped"
                    return
                action, state = policy.predict(np.asarray(obs)[None], state=state, episode_start=start)
                start = np.zeros(1, dtype=bool)
                obs, _, terminated, truncated, info = self.env.step(np.asarray(action)[0])
                with self._lock:
                    ep.path.append(self.spec.position(obs).round(3).tolist())
                if terminated or truncated:
                    break
                if self.pace > 0:
                    t_next += self.spec.control_dt / self.pace
                    delay = t_next - time.monotonic()
                    if delay > 0:
                        self._restart.wait(delay)
            reference = self.spec.references[demo]
            sea = metrics.swept_error_area(
                np.asarray(info["path"]), reference.subsample(min(100, reference.n_samples))
            )
            with self._lock:
                ep.done, ep.sea = True, float(sea)
                ep.status = "success" if info.get("is_success") else "time limit"
        except Exception as exc:  # the page shows it; the runner keeps serving
            with self._lock:
                ep.done, ep.status = True, f"error: {exc}"
