// rds-gym teach --web: draws the shape's demonstrations and the arm's paths on the canvas, polls the
// server while an episode runs, and turns a pointer drag into a correction stroke: millimetre points
// sampled every control period (pauses left out), sent as {"points": [[x, y], ...], "dt": s}.
"use strict";

(function () {
  const VIEW = 72; // mm: the canvas shows [-VIEW, VIEW]^2, the workspace box inside it
  const POLL_MS = 120;
  const MIN_STEP_MM = 0.2; // a sample that moved less than this is a pause, left out
  const canvas = document.getElementById("board");
  const ctx = canvas.getContext("2d");
  const messageBox = document.getElementById("message");
  const startSelect = document.getElementById("start");
  const runButton = document.getElementById("run");

  let demos = [];
  let state = null;
  let stroke = null; // the stroke being drawn: {points, latest, timer}
  let lastStroke = null; // {points, ok}
  let dtSeconds = 0.025;

  const scale = () => canvas.width / (2 * VIEW);
  const toPx = (p) => [(p[0] + VIEW) * scale(), (VIEW - p[1]) * scale()];
  const toMm = (px, py) => [px / scale() - VIEW, VIEW - py / scale()];

  const LOG_LENGTH = 6;
  const log = document.getElementById("log");
  function show(text, kind) {
    messageBox.textContent = text;
    messageBox.className = "message " + kind;
    if (kind === "info") return;
    const item = document.createElement("li");
    item.textContent = text;
    item.className = kind;
    log.insertBefore(item, log.firstChild);
    while (log.children.length > LOG_LENGTH) log.removeChild(log.lastChild);
  }

  function polyline(points, colour, width, dash) {
    if (!points || points.length === 0) return;
    ctx.save();
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.setLineDash(dash || []);
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    ctx.beginPath();
    points.forEach((p, i) => {
      const [x, y] = toPx(p);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.restore();
  }

  function dot(p, colour, radius) {
    const [x, y] = toPx(p);
    ctx.save();
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(x, y, radius, 0, 2 * Math.PI);
    ctx.fill();
    ctx.restore();
  }

  // The newest episode, and the newest finished one that ran before the latest update.
  function pathsToDraw() {
    if (!state || state.episodes.length === 0) return { now: null, before: null };
    const eps = state.episodes;
    const now = eps[eps.length - 1];
    let before = null;
    for (let i = eps.length - 1; i >= 0; i--) {
      if (eps[i].version < now.version && eps[i].demo === now.demo && eps[i].n_points > 1) {
        before = eps[i];
        break;
      }
    }
    return { now, before };
  }

  function draw() {
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (state) {
      const ws = state.workspace;
      const [x0, y0] = toPx([ws[0][0], ws[1][1]]);
      const [x1, y1] = toPx([ws[0][1], ws[1][0]]);
      ctx.fillStyle = "#f6f5ee";
      ctx.fillRect(x0, y0, x1 - x0, y1 - y0);
      ctx.strokeStyle = "#c9c6b5";
      ctx.lineWidth = 1;
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
      ctx.fillStyle = "#8d8a78";
      ctx.font = "12px system-ui, sans-serif";
      ctx.fillText("workspace (mm)", x0 + 4, y0 + 14);
    }
    demos.forEach((d) => polyline(d.pos, d.seen ? "#555" : "#aaa", d.seen ? 1.6 : 1.4, d.seen ? [] : [6, 4]));
    if (state) {
      dot(state.goal, "#2a9d3a", 5);
      dot(state.starts[state.start], "#1f5fd1", 5);
    }
    const { now, before } = pathsToDraw();
    if (before) polyline(before.path, "#e08a00", 2.5, [8, 5]);
    if (lastStroke) polyline(lastStroke.points, lastStroke.ok ? "#d11f3a" : "#b04ac0", lastStroke.ok ? 5 : 4, lastStroke.ok ? [] : [2, 6]);
    if (now) {
      polyline(now.path, "#1f5fd1", 2.5);
      if (now.path.length) dot(now.path[now.path.length - 1], "#1f5fd1", 6);
    }
    if (stroke) polyline(stroke.points, "#d11f3a", 5);
  }

  function fmt(x, digits) {
    return x === null || x === undefined ? "–" : Number(x).toFixed(digits);
  }

  function showStats() {
    if (!state) return;
    document.getElementById("title-shape").textContent = "(" + state.shape + ")";
    document.getElementById("learner").textContent = state.learner;
    document.getElementById("n-train").textContent =
      state.dataset_size === null ? "–" : String(state.dataset_size);
    document.getElementById("n-corrections").textContent = String(state.n_corrections);
    document.getElementById("n-rejected").textContent = String(state.n_rejected);
    const u = state.last_update;
    document.getElementById("last-update").textContent = u
      ? "#" + u.version + ": " + u.n_points + " points, " + fmt(1000 * u.seconds, 0) + " ms"
      : "–";
    const { now } = pathsToDraw();
    document.getElementById("episode").textContent = now
      ? "#" + now.id + " from start " + now.demo + ": " + now.status +
        (now.sea === null ? "" : ", SEA " + fmt(now.sea, 0) + " mm²")
      : "–";
    document.getElementById("saved").textContent = state.save_error
      ? "NOT saved: " + state.save_error
      : state.saved_sha256 ? "agent.npz sha256 " + state.saved_sha256.slice(0, 12) + "…" : "–";
  }

  async function poll() {
    try {
      const r = await fetch("/api/state", { cache: "no-store" });
      if (r.ok) {
        const first = state === null;
        state = await r.json();
        dtSeconds = state.control_dt;
        if (first) fillStarts();
        showStats();
        draw();
      }
    } catch (e) {
      show("the server does not answer (" + e + ")", "error");
    }
    setTimeout(poll, POLL_MS);
  }

  function fillStarts() {
    startSelect.innerHTML = "";
    state.starts.forEach((_, i) => {
      const o = document.createElement("option");
      o.value = String(i);
      o.textContent = i + (state.seen.includes(i) ? " (fitted on)" : " (held out)");
      startSelect.appendChild(o);
    });
    startSelect.value = String(state.start);
    show("Ready: the arm runs from the start of demonstration " + state.start + ". Draw a stroke to correct it.", "info");
  }

  async function post(url, body) {
    const r = await fetch(url, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: typeof body === "string" ? body : JSON.stringify(body),
    });
    let data = null;
    try {
      data = await r.json();
    } catch (e) {
      data = { error: "HTTP " + r.status + " " + r.statusText };
    }
    return { status: r.status, data };
  }

  // Send a stroke (mm points, period dt s); every answer ends as a message on the page.
  async function sendStroke(points, dt) {
    lastStroke = { points: points.filter((p) => p.every(Number.isFinite)), ok: true };
    show("learning the correction (" + points.length + " points)…", "info");
    try {
      const { status, data } = await post("/api/stroke", { points: points, dt: dt === undefined ? dtSeconds : dt });
      if (status === 200) {
        show(data.message, data.save_error ? "error" : "ok");
      } else {
        lastStroke.ok = false;
        show("Stroke refused (HTTP " + status + "): " + (data.error || "unknown error"), "error");
      }
      return { status, data };
    } catch (e) {
      lastStroke.ok = false;
      show("the stroke could not be sent: " + e, "error");
      return { status: 0, data: { error: String(e) } };
    } finally {
      draw();
    }
  }

  function pointerMm(ev) {
    const r = canvas.getBoundingClientRect();
    const px = ((ev.clientX - r.left) * canvas.width) / r.width;
    const py = ((ev.clientY - r.top) * canvas.height) / r.height;
    return toMm(px, py).map((v) => Math.round(v * 1000) / 1000);
  }

  function sample() {
    if (!stroke) return;
    const last = stroke.points[stroke.points.length - 1];
    if (Math.hypot(stroke.latest[0] - last[0], stroke.latest[1] - last[1]) >= MIN_STEP_MM) {
      stroke.points.push(stroke.latest);
      draw();
    }
  }

  canvas.addEventListener("pointerdown", (ev) => {
    if (ev.button !== 0) return;
    canvas.setPointerCapture(ev.pointerId);
    const p = pointerMm(ev);
    stroke = { points: [p], latest: p, timer: setInterval(sample, 1000 * dtSeconds) };
    ev.preventDefault();
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (stroke) stroke.latest = pointerMm(ev);
  });
  function finish(ev) {
    if (!stroke) return;
    clearInterval(stroke.timer);
    stroke.latest = pointerMm(ev);
    sample();
    const points = stroke.points;
    stroke = null;
    sendStroke(points, dtSeconds);
  }
  canvas.addEventListener("pointerup", finish);
  canvas.addEventListener("pointercancel", () => {
    if (stroke) clearInterval(stroke.timer);
    stroke = null;
    draw();
  });

  runButton.addEventListener("click", async () => {
    const { status, data } = await post("/api/run", { demo: Number(startSelect.value) });
    if (status === 200) show("running from the start of demonstration " + data.start, "info");
    else show("could not start (HTTP " + status + "): " + data.error, "error");
  });
  startSelect.addEventListener("change", () => runButton.click());

  // For scripted checks (the browser test): the same path a drawn stroke takes.
  window.rdsTeach = { sendStroke, toMm, toPx, get state() { return state; }, VIEW };

  fetch("/api/demonstrations")
    .then((r) => r.json())
    .then((d) => {
      demos = d;
      draw();
    })
    .catch((e) => show("could not load the demonstrations: " + e, "error"));
  poll();
})();
