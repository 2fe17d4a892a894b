"""The web teacher's page end to end in headless Chromium (Debian's chromium and chromium-driver, driven
by Selenium; nothing is downloaded): the path appears on the canvas over the demonstrations; a stroke
drawn with mouse events (dispatched through Chrome's DevTools Input domain, as a mouse makes them)
grows the learner's training set and changes its next path, which the page draws while it runs; a
click (one point), a stroke outside the workspace, a NaN and a flood each get a clear message on the
page and leave the saved agent file as it was, byte for byte.

Skipped, with the reason, where Chromium, its driver or Selenium is missing (``.ci/run`` installs them
and sets ``RDS_GYM_REQUIRE_BROWSER=1``, under which a missing browser fails instead).
Set ``RDS_GYM_WEB_SCREENSHOT=docs/teach_web.png`` to save the page after the correction.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
if not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)):
    WHY = "headless Chromium is not installed (apt-get install chromium chromium-driver; .ci/run does)"
    if os.environ.get("RDS_GYM_REQUIRE_BROWSER"):  # CI installed it: a missing browser is a failure
        pytest.fail(WHY, pytrace=False)
    pytest.skip(WHY, allow_module_level=True)
pytest.importorskip("flask", reason="the web teacher needs Flask: pip install -e '.[web]'")
webdriver = pytest.importorskip(
    "selenium.webdriver", reason="the browser test needs Selenium: pip install -e '.[test]'"
)

from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from werkzeug.serving import make_server  # noqa: E402

from rds_gym.agents.ds_agent import DSAgent  # noqa: E402
from rds_gym.teach.web.app import QuietHandler, create_app  # noqa: E402
from rds_gym.teach.web.session import Limits, WebTeacher  # noqa: E402

FAST = {
    "optimize_hyperparameters": False,
    "signal_variance": 1400.0,
    "squared_length_scale": 62.0,
    "noise_variance": 3.2,
}
"""The GP hyper-parameters ML-II finds on GShape (rounded), fixed: the fit takes ~1 s instead of ~10 s."""
MAX_STROKES = 4
"""The session's budget: the drawn stroke, the click, the stroke outside, the NaN; the flood gets none."""
FLOOD = 24


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, WebTeacher]]:
    teacher = WebTeacher(
        tmp_path_factory.mktemp("teach_web_browser"),
        shape="GShape",
        pace=8.0,  # live, but an episode in ~1 s
        limits=Limits(max_strokes=MAX_STROKES, window=120.0),
        learner_opts=FAST,
    )
    server = make_server("127.0.0.1", 0, create_app(teacher), threaded=True, request_handler=QuietHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1180,1000"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        driver.set_script_timeout(20)
        driver.get(f"http://127.0.0.1:{server.server_port}/")
        yield driver, teacher
    finally:
        driver.quit()
        server.shutdown()
        server.server_close()
        teacher.close()


def wait_for(check: Callable[[], Any], timeout: float = 15.0, what: str = "the page") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def page_state(driver: Any) -> Any:
    return driver.execute_script("return window.rdsTeach && window.rdsTeach.state")


def colour_pixels(driver: Any, rgb: tuple[int, int, int]) -> int:
    """Canvas pixels within 40 of ``rgb`` (per channel)."""
    return int(
        driver.execute_script(
            """const c = document.getElementById('board'), [r, g, b] = arguments[0];
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let n = 0;
            for (let i = 0; i < d.length; i += 4)
              if (Math.abs(d[i] - r) < 40 && Math.abs(d[i + 1] - g) < 40 && Math.abs(d[i + 2] - b) < 40) n++;
            return n;""",
            list(rgb),
        )
    )


BLUE, GREY, RED, ORANGE = (31, 95, 209), (85, 85, 85), (209, 31, 58), (224, 138, 0)


def messages(driver: Any) -> str:
    box = driver.find_element(By.ID, "message").text
    log = driver.find_element(By.ID, "log").text
    return box + "\n" + log


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def viewport_px(driver: Any) -> Callable[[Any], tuple[float, float]]:
    """Millimetres to the viewport's CSS pixels over the canvas (the page's own mapping, read once)."""
    box = driver.execute_script(
        """const c = document.getElementById('board'), r = c.getBoundingClientRect();
        return [r.left + c.clientLeft, r.top + c.clientTop, c.clientWidth / c.width,
                window.rdsTeach.VIEW, c.width];"""
    )
    left, top, css, view, width = (float(v) for v in box)
    scale = width / (2 * view) * css

    def to_px(mm: Any) -> tuple[float, float]:
        return left + (float(mm[0]) + view) * scale, top + (view - float(mm[1])) * scale

    return to_px


def mouse(driver: Any, kind: str, xy: tuple[float, float]) -> None:
    """One input event as a person's mouse makes it (Chrome DevTools' Input domain: trusted events)."""
    args: dict[str, Any] = {"type": kind, "x": xy[0], "y": xy[1], "button": "left", "pointerType": "mouse"}
    args["buttons"] = 0 if kind == "mouseReleased" else 1
    if kind != "mouseMoved":
        args["clickCount"] = 1
    driver.execute_cdp_cmd("Input.dispatchMouseEvent", args)


def drag(driver: Any, points_mm: list[Any], pause: float = 0.03) -> None:
    """Press at the first point, move through the others (pausing, so the page samples them), release."""
    to_px = viewport_px(driver)
    mouse(driver, "mousePressed", to_px(points_mm[0]))
    for p in points_mm[1:]:
        time.sleep(pause)
        mouse(driver, "mouseMoved", to_px(p))
    time.sleep(pause)
    mouse(driver, "mouseReleased", to_px(points_mm[-1]))


def outward_stroke(path: np.ndarray, n: int = 100, out: float = 10.0) -> list[np.ndarray]:
    """What a person who wants the shape drawn larger draws: from the path's start, moving out to ``out``
    mm outside it over its first 25 steps, then along it (its first ``n`` steps, every second one: a hand
    twice as fast as the arm)."""
    seg = np.asarray(path[:n], dtype=float)
    tangent = np.gradient(seg, axis=0)
    normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    ramp = np.clip(np.arange(len(seg)) / 25, 0, 1)[:, None]
    return list((seg + out * ramp * normal)[::2])


def test_the_page_teaches_and_refuses_bad_strokes(page: tuple[Any, WebTeacher]) -> None:
    driver, teacher = page
    # The first path over the demonstrations.
    teacher.wait_idle()
    first = wait_for(lambda: (s := page_state(driver)) and s["episodes"][-1]["done"] and s, what="the path")
    assert first["episodes"][-1]["status"] == "success"
    assert colour_pixels(driver, GREY) > 500 and colour_pixels(driver, BLUE) > 300
    assert "success" in driver.find_element(By.ID, "episode").text
    path_before = np.asarray(first["episodes"][-1]["path"])
    file_before = sha(teacher.agent_path)

    # A correction drawn with the pointer: from the arm's start, out to 10 mm outside its path, along it.
    stroke = outward_stroke(path_before)
    drag(driver, stroke)
    # Live: the page shows the new episode while it runs.
    running = wait_for(
        lambda: (s := page_state(driver)) and s["episodes"][-1]["version"] == 1
        and not s["episodes"][-1]["done"] and s["episodes"][-1]["n_points"] > 5 and s,
        what="the new episode running on the page",
    )  # fmt: skip
    assert running["episodes"][-1]["n_points"] < 200  # a partial path: drawn as it runs
    wait_for(lambda: "correction 1 learned" in messages(driver), what="the correction's message")
    after = wait_for(
        lambda: (s := page_state(driver)) and s["version"] == 1 and s["episodes"][-1]["version"] == 1
        and s["episodes"][-1]["done"] and s,
        what="the new path",
    )  # fmt: skip
    assert after["dataset_size"] > first["dataset_size"] and after["n_corrections"] == 1
    assert teacher.corrections[0]["dt"] == pytest.approx(teacher.spec.control_dt)
    assert len(teacher.corrections[0]["points"]) >= 10  # the page sampled the drag
    path_after = np.asarray(after["episodes"][-1]["path"])
    n = min(len(path_before), len(path_after))
    assert np.max(np.linalg.norm(path_after[:n] - path_before[:n], axis=1)) > 5.0  # mm
    gap = np.min(np.linalg.norm(path_after[:, None] - path_before[None], axis=2), axis=1)
    assert gap.max() > 5.0  # mm: the new path leaves the old one (it follows the stroke outward)
    assert colour_pixels(driver, RED) > 100 and colour_pixels(driver, ORANGE) > 100  # stroke, old path
    assert sha(teacher.agent_path) != file_before and sha(teacher.agent_path) == after["saved_sha256"]
    shot = os.environ.get("RDS_GYM_WEB_SCREENSHOT")
    if shot:
        driver.save_screenshot(shot)

    # Bad strokes: each gets its message on the page; the saved agent stays byte for byte.
    saved = teacher.agent_path.read_bytes()
    drag(driver, [np.zeros(2)])  # a click: one point
    wait_for(lambda: "1 point(s)" in messages(driver), what="the one-point message")
    drag(driver, [np.array([-70.0, -50.0 + 4 * k]) for k in range(8)])  # left of the workspace box
    wait_for(lambda: "outside the task's workspace" in messages(driver), what="the outside message")
    driver.execute_script("window.rdsTeach.sendStroke([[NaN, 1.0], [2.0, 3.0], [4.0, 5.0]], 0.025)")
    wait_for(lambda: "non-finite" in messages(driver), what="the NaN message")
    assert teacher.agent_path.read_bytes() == saved
    assert page_state(driver)["version"] == 1

    # A flood of valid strokes past the budget: each is refused, the page says so, nothing changes.
    driver.execute_script(
        """const s = arguments[0];
        window.floodDone = false;
        Promise.all(Array.from({length: arguments[1]}, () => window.rdsTeach.sendStroke(s, 0.025)))
          .then((rs) => { window.floodCodes = rs.map((r) => r.status); window.floodDone = true; });""",
        [[float(v) for v in p] for p in stroke[::3]],
        FLOOD,
    )
    wait_for(lambda: driver.execute_script("return window.floodDone"), what="the flood's answers")
    assert driver.execute_script("return window.floodCodes") == [429] * FLOOD
    assert "too many strokes" in messages(driver)
    state = wait_for(
        lambda: (s := page_state(driver)) and s["n_rejected"] == 3 + FLOOD and s, what="the count"
    )
    assert state["n_corrections"] == 1 and state["version"] == 1
    assert teacher.agent_path.read_bytes() == saved
    assert DSAgent.load(teacher.agent_path).learner.n_train == teacher.learner.dataset_size()
