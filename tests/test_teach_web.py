"""The web teacher's server (rds_gym.teach.web) through Flask's test client: a stroke becomes a
correction and changes the next path; every bad stroke is refused with a message and leaves the learner
and the saved agent file as they were. The page itself is tested in headless Chromium
(test_teach_web_browser.py)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("flask", reason="the web teacher needs Flask: pip install -e '.[web]'")

from rds_gym.agents.ds_agent import DSAgent  # noqa: E402
from rds_gym.teach.web.app import create_app  # noqa: E402
from rds_gym.teach.web.session import AGENT_FILE, CORRECTIONS_FILE, Limits, WebTeacher  # noqa: E402

FAST = {
    "optimize_hyperparameters": False,
    "signal_variance": 1400.0,
    "squared_length_scale": 62.0,
    "noise_variance": 3.2,
}
"""The GP hyper-parameters ML-II finds on GShape (rounded), fixed: the fit takes ~1 s instead of ~10 s."""


class Clock:
    """The rate limit's time, moved by hand."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Any:
    clock = Clock()
    out = tmp_path_factory.mktemp("teach_web")
    teacher = WebTeacher(
        out,
        shape="GShape",
        pace=0,
        limits=Limits(max_strokes=1000, window=10.0),
        learner_opts=FAST,
        clock=clock,
    )
    teacher.wait_idle()
    client = create_app(teacher).test_client()
    yield teacher, client, clock
    teacher.close()


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def post(client: Any, url: str, body: Any, raw: bool = False) -> Any:
    data = body if raw else json.dumps(body)
    return client.post(url, data=data, content_type="application/json")


def stroke_from_start(teacher: WebTeacher, n: int = 30, step: tuple[float, float] = (1.0, -0.6)) -> list:
    x0 = np.asarray(teacher.spec.starts[teacher.start], dtype=float)
    return [(x0 + k * np.asarray(step)).round(3).tolist() for k in range(n)]


def test_state_has_the_demonstrations_a_finished_path_and_the_saved_agent(served: Any) -> None:
    teacher, client, _ = served
    demos = client.get("/api/demonstrations").get_json()
    assert len(demos) == 7 and [d["seen"] for d in demos] == [True] * 3 + [False] * 4
    state = client.get("/api/state").get_json()
    assert state["shape"] == "GShape" and state["learner"] == "Linear+RDS"
    assert state["workspace"] == [[-60.0, 60.0], [-60.0, 60.0]]
    assert state["start"] == 3  # the first held-out demonstration
    ep = state["episodes"][-1]
    assert ep["done"] and ep["status"] == "success" and ep["n_points"] > 100 and ep["sea"] > 0
    assert np.allclose(ep["path"][0], teacher.spec.starts[3], atol=1.0)  # from that start
    agent = DSAgent.load(teacher.agent_path)
    assert agent.learner.n_train == state["dataset_size"] == 270  # 3 demonstrations x 90 points
    assert state["saved_sha256"] == sha(teacher.agent_path)
    page = client.get("/")
    assert page.status_code == 200 and b'id="board"' in page.data
    assert client.get("/static/teach.js").status_code == 200


def test_a_stroke_grows_the_training_set_saves_and_changes_the_next_path(served: Any) -> None:
    teacher, client, _ = served
    before = client.get("/api/state").get_json()
    path_before = np.asarray(before["episodes"][-1]["path"])
    file_before = sha(teacher.agent_path)
    r = post(client, "/api/stroke", {"points": stroke_from_start(teacher), "dt": 0.025})
    assert r.status_code == 200, r.get_json()
    assert "correction" in r.get_json()["message"] and "saved" in r.get_json()["message"]
    teacher.wait_idle()
    after = client.get("/api/state").get_json()
    assert after["version"] == before["version"] + 1 and after["n_corrections"] == before["n_corrections"] + 1
    assert after["dataset_size"] > before["dataset_size"]
    assert after["last_update"]["record"]["means"] == "add_demonstration"
    ep = after["episodes"][-1]
    assert ep["version"] == after["version"] and ep["done"] and ep["demo"] == before["start"]
    path_after = np.asarray(ep["path"])
    n = min(len(path_before), len(path_after))
    assert np.max(np.linalg.norm(path_after[:n] - path_before[:n], axis=1)) > 5.0  # mm: visibly changed
    assert sha(teacher.agent_path) != file_before and after["saved_sha256"] == sha(teacher.agent_path)
    assert DSAgent.load(teacher.agent_path).learner.n_train == after["dataset_size"]
    saved = json.loads((teacher.out / CORRECTIONS_FILE).read_text())
    assert len(saved["corrections"]) == after["n_corrections"] and saved["learner"] == "Linear+RDS"


NAN = '{"points": [[NaN, 1.0], [2.0, 3.0]], "dt": 0.025}'
BAD_STROKES = [
    ("NaN literal", NAN, 400, "non-finite"),
    (
        "null (NaN as JSON.stringify sends it)",
        '{"points": [[1.0, null], [2.0, 3.0]], "dt": 0.025}',
        400,
        "non-finite",
    ),
    ("Infinity", '{"points": [[1.0, Infinity], [2.0, 3.0]], "dt": 0.025}', 400, "non-finite"),
    ("one point", {"points": [[1.0, 2.0]], "dt": 0.025}, 400, "1 point(s)"),
    ("no point", {"points": [], "dt": 0.025}, 400, "0 point(s)"),
    ("outside the workspace", {"points": [[10.0, 10.0], [70.0, 10.0]], "dt": 0.025}, 400, "outside"),
    ("3-D points", {"points": [[1, 2, 3], [4, 5, 6]], "dt": 0.025}, 400, "pair"),
    ("a string number", {"points": [["1", 2], [3, 4]], "dt": 0.025}, 400, "numbers"),
    ("a boolean", {"points": [[True, 2], [3, 4]], "dt": 0.025}, 400, "numbers"),
    ("points not a list", {"points": "M 0 0 L 1 1", "dt": 0.025}, 400, "list of [x, y]"),
    ("too many points", {"points": [[0.01 * k, 0.0] for k in range(2001)], "dt": 0.025}, 400, "more than"),
    ("no dt", {"points": [[1, 2], [3, 4]]}, 400, "'dt'"),
    ("dt out of range", {"points": [[1, 2], [3, 4]], "dt": 50}, 400, "outside"),
    ("dt NaN", '{"points": [[1, 2], [3, 4]], "dt": NaN}', 400, "'dt'"),
    (
        "a module named",
        {"points": [[1, 2], [3, 4]], "dt": 0.025, "learner": "os.system"},
        400,
        "unknown field",
    ),
    ("a file named", {"points": [[1, 2], [3, 4]], "dt": 0.025, "out": "/etc/passwd"}, 400, "unknown field"),
    ("not an object", [[1, 2], [3, 4]], 400, "JSON object"),
    ("not JSON", "{points: oops", 400, "not valid JSON"),
]


@pytest.mark.parametrize(
    ("body", "status", "words"), [b[1:] for b in BAD_STROKES], ids=[b[0] for b in BAD_STROKES]
)
def test_a_bad_stroke_is_refused_with_a_message_and_changes_nothing(
    served: Any, body: Any, status: int, words: str
) -> None:
    teacher, client, _ = served
    state = client.get("/api/state").get_json()
    file_before = teacher.agent_path.read_bytes()
    r = post(client, "/api/stroke", body, raw=isinstance(body, str))
    assert r.status_code == status
    assert words in r.get_json()["error"], r.get_json()
    after = client.get("/api/state").get_json()
    assert (after["version"], after["dataset_size"]) == (state["version"], state["dataset_size"])
    assert after["n_rejected"] == state["n_rejected"] + 1
    assert teacher.agent_path.read_bytes() == file_before


def test_other_content_types_and_oversized_bodies_are_refused(served: Any) -> None:
    teacher, client, _ = served
    file_before = teacher.agent_path.read_bytes()
    r = client.post(
        "/api/stroke", data='{"points": [[1, 2], [3, 4]], "dt": 0.025}', content_type="text/plain"
    )
    assert r.status_code == 415 and "application/json" in r.get_json()["error"]  # a cross-site form post
    big = json.dumps({"points": [[1.0, 2.0]] * 40_000, "dt": 0.025})
    assert len(big) > teacher.limits.max_body
    r = post(client, "/api/stroke", big, raw=True)
    assert r.status_code == 413 and "too large" in r.get_json()["error"]
    r = client.get("/api/state", headers={"Host": "attacker.example"})
    assert r.status_code == 400  # TRUSTED_HOSTS: no DNS rebinding onto the local server
    assert teacher.agent_path.read_bytes() == file_before


def test_a_flood_is_refused_past_the_rate_limit_and_the_window_frees_it(
    served: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    teacher, client, clock = served
    limits = Limits(max_strokes=3, window=10.0)
    monkeypatch.setattr(teacher, "limits", limits)  # this test's own budget
    clock.now += 100.0  # an empty window
    file_before = teacher.agent_path.read_bytes()
    codes = [post(client, "/api/stroke", {"points": [[1.0, 2.0]], "dt": 0.025}).status_code for _ in range(8)]
    assert codes == [400] * 3 + [429] * 5
    r = post(client, "/api/stroke", {"points": stroke_from_start(teacher), "dt": 0.025})
    assert r.status_code == 429 and "too many strokes" in r.get_json()["error"]
    assert teacher.agent_path.read_bytes() == file_before  # the valid one in the flood was not learned
    clock.now += limits.window + 0.1
    version = client.get("/api/state").get_json()["version"]
    r = post(client, "/api/stroke", {"points": stroke_from_start(teacher), "dt": 0.025})
    assert r.status_code == 200 and client.get("/api/state").get_json()["version"] == version + 1
    teacher.wait_idle()


def test_a_stroke_while_another_is_learned_is_refused(served: Any) -> None:
    teacher, client, _ = served
    file_before = teacher.agent_path.read_bytes()
    with teacher._update_lock:  # a correction being learned
        r = post(client, "/api/stroke", {"points": stroke_from_start(teacher), "dt": 0.025})
    assert r.status_code == 429 and "busy" in r.get_json()["error"]
    assert teacher.agent_path.read_bytes() == file_before


def test_a_failed_update_and_a_failed_save_leave_the_file_as_it_was(
    served: Any, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    teacher, client, _ = served
    state = client.get("/api/state").get_json()
    file_before = teacher.agent_path.read_bytes()

    def broken(segments: Any, pairs: Any = None) -> Any:
        raise np.linalg.LinAlgError("the GP's kernel matrix is not positive definite")

    with monkeypatch.context() as m:
        m.setattr(teacher.learner, "update", broken)
        r = post(client, "/api/stroke", {"points": stroke_from_start(teacher), "dt": 0.025})
    assert r.status_code == 400 and "not positive definite" in r.get_json()["error"]
    assert client.get("/api/state").get_json()["version"] == state["version"]
    assert teacher.agent_path.read_bytes() == file_before

    blocked = tmp_path / "agent.npz"
    blocked.mkdir()  # a directory where the file would go: the atomic save refuses it
    with monkeypatch.context() as m:
        m.setattr(teacher, "agent_path", blocked)
        r = post(client, "/api/stroke", {"points": stroke_from_start(teacher, step=(0.8, 0.8)), "dt": 0.025})
        body = r.get_json()
        assert r.status_code == 200 and body["save_error"] and "NOT saved" in body["message"]
        assert client.get("/api/state").get_json()["save_error"]
    assert teacher.agent_path.read_bytes() == file_before and not any(blocked.iterdir())
    teacher.wait_idle()


def test_run_takes_a_start_index_only(served: Any) -> None:
    teacher, client, _ = served
    for bad in ("3", 7, -1, True, 2.0, [3]):
        r = post(client, "/api/run", {"demo": bad})
        assert r.status_code == 400 and "start must be a demonstration index" in r.get_json()["error"]
    r = post(client, "/api/run", {"demo": 1, "module": "os"})
    assert r.status_code == 400 and "unknown field" in r.get_json()["error"]
    r = post(client, "/api/run", {"demo": 0})
    assert r.status_code == 200 and r.get_json()["start"] == 0
    ep = teacher.wait_idle()
    assert ep["demo"] == 0 and np.allclose(ep["path"][0], teacher.spec.starts[0], atol=1.0)
    post(client, "/api/run", {"demo": 3})
    teacher.wait_idle()


def test_a_new_server_on_the_same_folder_replays_the_session(served: Any, tmp_path: Path) -> None:
    import shutil

    teacher, _, _ = served
    teacher.wait_idle()
    assert teacher.corrections, "the earlier tests taught corrections"
    shutil.copytree(teacher.out, tmp_path / "web")
    again = WebTeacher(tmp_path / "web", shape="GShape", pace=0, learner_opts=FAST)
    try:
        assert again.version == teacher.version and len(again.corrections) == len(teacher.corrections)
        assert again.learner.dataset_size() == teacher.learner.dataset_size()
        assert DSAgent.load(again.agent_path).learner.n_train == teacher.learner.dataset_size()
    finally:
        again.close()
    before = (tmp_path / "web" / AGENT_FILE).read_bytes()
    with pytest.raises(ValueError, match="holds another session"):
        WebTeacher(tmp_path / "web", shape="Angle", pace=0, learner_opts=FAST)
    assert (tmp_path / "web" / AGENT_FILE).read_bytes() == before  # another session's agent is kept


def test_files_are_named_by_the_server(served: Any) -> None:
    teacher, _, _ = served
    assert teacher.agent_path == teacher.out / AGENT_FILE
    assert sorted(p.name for p in teacher.out.iterdir()) == sorted([AGENT_FILE, CORRECTIONS_FILE])


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--port", "70000"], "--port must be in 0..65535"),
        (["--pace", "-1"], "--pace must be a finite number >= 0"),
        (["--pace", "inf"], "--pace must be a finite number >= 0"),
        (["--shape", "Nope"], "unknown LASA shape"),
        (["--learner", "os.system"], "invalid choice"),
    ],
)
def test_teach_web_refuses_bad_options_before_any_work(
    argv: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from rds_gym.cli import main

    try:
        code = main(["teach", "--web", "--out", str(tmp_path / "teach"), *argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "teach").exists()


def test_teach_web_out_must_be_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rds_gym.cli import main

    (tmp_path / "file").write_text("x")
    assert main(["teach", "--web", "--out", str(tmp_path / "file")]) == 2
    assert "is not a directory" in capsys.readouterr().err
