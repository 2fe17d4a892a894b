"""The bench's figures read well: every agent its own colour and marker, units on every axis, titles
that say what the run holds, no fake position for agents that train on no environment sample."""

from __future__ import annotations

import zlib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rds_gym.bench import figures
from rds_gym.bench.runner import Job
from rds_gym.bench.tables import curve_rows, episode_rows

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
AGENTS = {  # agent -> (kind, SEA level, env samples)
    "base-ds": ("reference", 900.0, 0),
    "tracker": ("reference", 60.0, 0),
    "zero": ("reference", 1200.0, 0),
    "Linear+RDS": ("ds", 200.0, 0),
    "SEDS": ("ds", 300.0, 0),
    "bc": ("learned", 120.0, 0),
    "bc-ppo-kl": ("learned", 120.0, 4000),  # the same level as bc: must not hide under it
    "ppo": ("learned", 150.0, 4000),
}


def _record(agent: str, env_id: str, shape: str | None, draws: int = 0) -> dict[str, Any]:
    kind, level, samples = AGENTS[agent]
    rng = np.random.default_rng(zlib.crc32(f"{agent}/{shape}".encode()))
    eps = [
        {"demo": d, "condition": "clean", "split": "seen" if d < 3 else "held-out", "success": level < 1000,
         "success_loose": True, "stalled": False, "sea": level * rng.uniform(0.8, 1.2), "sea_floor": 1.0,
         "shape_error": 1.0,
         "final_distance": 0.5, "time_to_goal": 3.0, "steps": 10, "path": [[30 - t, 9] for t in range(5)]}
        for d in range(7)
    ]  # fmt: skip
    for demo in range(3 if draws else 0):  # offset starts only where the protocol runs them
        for offset in (0.0, 5.0):
            for k in range(1 if offset == 0 else draws):
                eps.append({"demo": demo, "condition": "offset", "split": "seen", "offset_mm": offset,
                            "draw": k, "success": True, "success_loose": True, "stalled": k == 0 < offset,
                            "sea": level * (1 + offset / 10), "shape_error": 1.0, "final_distance": 0.5,
                            "time_to_goal": 3.0, "steps": 10})  # fmt: skip
    steps = 1000 if kind == "learned" else 0
    curve = [] if not samples else [{"env_steps": s, "sea": level * (3 - s / 2000), "success": s / 4000}
                                    for s in range(0, samples + 1, 1000)]  # fmt: skip
    job = Job(agent, env_id, shape, 0, steps, "skill-quick-v1")
    seconds = 0.0 if kind == "reference" else 2.0
    return {"job": asdict(job), "job_id": job.job_id, "kind": kind, "status": "ok", "env_samples": samples,
            "train_seconds": seconds, "curve": curve, "episodes": eps}  # fmt: skip


def _records(agents: tuple[str, ...] = tuple(AGENTS), draws: int = 2) -> list[dict[str, Any]]:
    return [_record(a, LASA, s, draws if s == "Sshape" else 0) for s in ("Angle", "Sshape") for a in agents]


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The figures the functions build, kept open (instead of saved) for the test to read."""
    kept: list[Any] = []
    monkeypatch.setattr(figures, "save", lambda fig, path: kept.append(fig) or path)
    yield kept
    for fig in kept:
        figures.plt.close(fig)


def _legend_entries(fig: Any) -> dict[str, tuple[Any, str]]:
    """Label → (colour, marker) of every labelled line or error-bar series the figure's legends show."""
    import matplotlib.colors as mcolors

    shown = {t.get_text() for lg in fig.legends for t in lg.get_texts()}
    shown |= {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()}
    out = {}
    for ax in fig.axes:
        series = [(c.get_label(), c.lines[0]) for c in ax.containers if hasattr(c, "has_xerr")]
        series += [(line.get_label(), line) for line in ax.get_lines()]
        for label, line in series:
            if label in shown and label not in out:
                out[label] = (mcolors.to_hex(line.get_color()), line.get_marker())
    assert set(out) == shown, (set(out), shown)
    return out


def _distinct(entries: dict[str, tuple[Any, str]]) -> None:
    colours = [c for c, _ in entries.values()]
    markers = [m for _, m in entries.values()]
    assert len(set(colours)) == len(colours), entries  # a colour of its own
    assert len(set(markers)) == len(markers), entries  # and a marker of its own
    assert all(m not in (None, "", "None") for m in markers), entries


def _title(fig: Any) -> str:
    """The figure's title, its wrapped lines joined."""
    return " ".join(fig.get_suptitle().split())


def _axis_labels(fig: Any) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()] + [
        ax.get_xlabel() for ax in fig.axes if ax.get_xlabel()
    ]


def test_styles_give_every_agent_its_own_colour_and_marker_and_its_kind_a_line():
    kinds = {f"ds{i}": "ds" for i in range(10)} | {f"rl{i}": "learned" for i in range(9)}
    styles = figures.agent_styles(kinds | {"zero": "reference"})
    assert len({str(s["color"]) for s in styles.values()}) == len(styles) == 20
    assert len({s["marker"] for s in styles.values()}) == 20
    assert {s["ls"] for a, s in styles.items() if kinds.get(a) == "ds"} == {"--"}
    assert styles["zero"]["ls"] == ":" and styles["rl0"]["ls"] == "-"
    assert figures.sea_unit(LASA) == "mm²" and figures.sea_unit(JOINT) == "rad²"


def test_the_headline_gives_zero_sample_agents_their_own_panel(drawn, tmp_path: Path):
    records = _records()
    rows = episode_rows(records)
    assert figures.headline(rows, curve_rows(records), LASA, tmp_path / "h.png") is not None
    (fig,) = drawn
    entries = _legend_entries(fig)
    assert {label.split(" (")[0] for label in entries} == set(AGENTS)
    _distinct(entries)
    labels = _axis_labels(fig)
    assert any("SEA [mm²]" in t for t in labels) and any("success" in t for t in labels)
    # bc (no environment sample) sits in the no-sample panel; bc-ppo-kl's curve in the other
    none_panel, learned_panel = fig.axes[2], fig.axes[3]
    assert [t.get_text() for t in none_panel.get_xticklabels()] == [
        "base-ds", "tracker", "zero", "Linear+RDS", "SEDS", "bc"
    ]  # fmt: skip
    assert learned_panel.get_xlabel() == "environment samples (training)"
    assert all(ax.get_xscale() == "linear" for ax in fig.axes)  # no log axis of samples
    title = _title(fig)
    assert "Angle, Sshape" in title and "6 agents trained on no environment sample" in title
    assert "2 learned agents against samples" in title
    # a run with no learned curve says nothing of learned agents, and has no panel for them
    drawn.clear()
    ds_only = _records(("base-ds", "tracker", "Linear+RDS"))
    figures.headline(episode_rows(ds_only), curve_rows(ds_only), LASA, tmp_path / "h2.png")
    assert "learned" not in _title(drawn[0]) and len(drawn[0].axes) == 2


def test_the_offsets_title_names_only_the_kinds_and_draws_present(drawn, tmp_path: Path):
    ds_only = _records(("Linear+RDS", "SEDS"), draws=2)
    assert figures.offsets_figure(episode_rows(ds_only), LASA, tmp_path / "o.png") is not None
    fig = drawn[-1]
    assert "2 seeded draws" in _title(fig) and "(Sshape)" in _title(fig)
    legend_title = fig.legends[0].get_title().get_text()
    assert legend_title == "DS agents dashed"  # no "learned agents solid" when none is in the run
    assert any("SEA [mm²]" in t for t in _axis_labels(fig))
    assert any("[mm]" in ax.get_xlabel() for ax in fig.axes)
    all_kinds = _records(draws=3)
    figures.offsets_figure(episode_rows(all_kinds), LASA, tmp_path / "o2.png")
    fig = drawn[-1]
    assert (
        fig.legends[0].get_title().get_text()
        == "learned agents solid, DS agents dashed, reference agents dotted"
    )
    assert "3 seeded draws" in _title(fig)
    _distinct(_legend_entries(fig))


def test_the_profiles_figure_styles_every_agent_apart(drawn, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    from rds_gym.bench import aggregate

    def profiles(matrices, taus):  # the drawing is tested here, rliable's bootstrap in test_aggregate
        curves = {a: np.clip(1 - taus + i / 10, 0, 1) for i, a in enumerate(matrices)}
        return curves, {a: (c - 0.05, c + 0.05) for a, c in curves.items()}

    monkeypatch.setattr(aggregate, "performance_profiles", profiles)
    records = _records()
    assert figures.profiles_figure(episode_rows(records), LASA, tmp_path / "p.png") is not None
    entries = _legend_entries(drawn[-1])
    assert set(AGENTS) <= set(entries)
    _distinct(entries)


def test_bars_write_zero_samples_in_words_and_put_units_on_the_axes(drawn, tmp_path: Path):
    records = [_record(a, JOINT, None) for a in ("base-ds", "Linear+RDS", "bc-ppo-kl")]
    assert figures.bars(episode_rows(records), JOINT, tmp_path / "b.png") is not None
    fig = drawn[-1]
    labels = _axis_labels(fig)
    assert "median SEA [rad²] (lower is better)" in labels and "training wall-clock [s]" in labels
    samples = next(ax for ax in fig.axes if ax.get_xlabel() == "training environment samples")
    assert samples.get_xscale() == "linear" and samples.get_xlim()[0] == 0
    notes = [t.get_text() for t in samples.texts]
    assert notes.count("0 (none)") == 2  # base-ds and Linear+RDS train on no sample
    drawn.clear()  # no agent trained on samples: no scale of samples at all, the rows say 0
    figures.bars(episode_rows(records[:2]), JOINT, tmp_path / "b2.png")
    samples = next(ax for ax in drawn[-1].axes if ax.get_xlabel() == "training environment samples")
    assert list(samples.get_xticks()) == [] and [t.get_text() for t in samples.texts] == ["0 (none)"] * 2
    seconds = next(ax for ax in fig.axes if ax.get_xlabel() == "training wall-clock [s]")
    assert [t.get_text() for t in seconds.texts] == ["0 s"]  # the reference agent
    assert _title(fig).startswith(f"{JOINT}: 3 agents")  # no "(-)" for a task without shapes


def test_paths_have_millimetre_axes_and_a_key(drawn, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    from rds_gym.data import lasa

    demo = type("Demo", (), {"pos": np.zeros((3, 2))})()
    monkeypatch.setattr(lasa, "load", lambda shape: type("Shape", (), {"demos": [demo]})())
    records = _records(("Linear+RDS", "SEDS", "bc", "ppo", "zero"))
    assert figures.paths_figure(records, "Angle", tmp_path / "paths.png") is not None
    fig = drawn[-1]
    labels = _axis_labels(fig)
    assert "x [mm]" in labels and "y [mm]" in labels
    keys = {t.get_text() for t in fig.legends[0].get_texts()}
    assert keys == {"seen starts (trained on)", "held-out starts", "demonstrations", "goal"}


def test_the_colour_key_is_drawn_below_a_recorded_frame():
    from rds_gym.envs import render

    frame = np.full((120, 200, 3), 128, np.uint8)
    keyed = render.draw_colour_key(frame, title="DMP on Angle")
    assert keyed.shape[1] == 200 and keyed.shape[0] > 120 and keyed.dtype == np.uint8
    assert np.array_equal(keyed[:120], frame)  # the scene is not covered
    strip = keyed[120:].reshape(-1, 3)
    for _, rgb in render.COLOUR_KEY:  # every colour has its swatch
        assert np.all(strip == np.array(rgb, np.uint8), axis=1).sum() > 20, rgb
