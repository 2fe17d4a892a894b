"""Teaching: corrections, the learners' update paths, the simulated teacher, a quick session."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest

from rds_gym.data import Demonstration
from rds_gym.teach import MAX_CORRECTION_POINTS, CorrectionError, correction_from_path
from rds_gym.teach.learners import LEARNERS, RL_LEARNERS, UpdateRecord, make_learner

LASA = "rds_gym/LasaDraw-v0"
FAST_RDS = {"optimize_hyperparameters": False, "squared_length_scale": 100.0}


@pytest.fixture(scope="module")
def lasa_spec():
    import gymnasium as gym

    import rds_gym  # noqa: F401
    from rds_gym.envs import task_spec

    env = gym.make(LASA, shape="Angle")
    try:
        return task_spec(env)
    finally:
        env.close()


def _stroke(spec, n=30, shift=15.0):
    """A path beside demonstration 0's first part, ``shift`` mm off it."""
    d = spec.demonstrations[0]
    idx = np.linspace(0, d.n_samples // 3, n).round().astype(int)
    return d.pos[idx] + np.array([shift, -shift])


# -- corrections ------------------------------------------------------------------------------------
def test_correction_from_path_velocities_and_time(lasa_spec):
    pos = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 4.0]])
    demo = correction_from_path(pos, 0.5, lasa_spec)
    assert isinstance(demo, Demonstration)
    assert np.allclose(demo.t, [0.0, 0.5, 1.0])
    assert np.allclose(demo.vel, np.gradient(pos, 0.5, axis=0))
    later = correction_from_path(pos, 0.5, lasa_spec, t0=2.0)
    assert np.allclose(later.t, [2.0, 2.5, 3.0])


@pytest.mark.parametrize(
    ("pos", "dt", "words"),
    [
        (np.array([[0.0, 0.0], [np.nan, 1.0]]), 0.025, "non-finite"),
        (np.array([[0.0, np.inf], [1.0, 1.0], [2.0, 2.0]]), 0.025, "non-finite"),
        (np.array([[0.0, 0.0]]), 0.025, "at least 2"),
        (np.zeros((0, 2)), 0.025, "at least 2"),
        (np.array([[0.0, 0.0], [500.0, 0.0]]), 0.025, "outside the task's workspace"),
        (np.zeros((MAX_CORRECTION_POINTS + 1, 2)), 0.025, "more than"),
        (np.zeros((5, 3)), 0.025, "shape (T, 2)"),
        (np.zeros(5), 0.025, "shape (T, 2)"),
        ([["a", "b"], ["c", "d"]], 0.025, "array of numbers"),
        (np.zeros((5, 2)), 0.0, "dt must be positive"),
        (np.zeros((5, 2)), float("nan"), "dt must be finite"),
        (np.zeros((5, 2)), "0.1", "dt must be a real number"),
    ],
)
def test_correction_refusals(lasa_spec, pos, dt, words):
    with pytest.raises(CorrectionError, match=None) as err:
        correction_from_path(pos, dt, lasa_spec)
    assert words in str(err.value)
    assert isinstance(err.value, ValueError)


def test_correction_bound_is_inclusive(lasa_spec):
    demo = correction_from_path(np.zeros((MAX_CORRECTION_POINTS, 2)) + 1.0, 0.01, lasa_spec)
    assert demo.n_samples == MAX_CORRECTION_POINTS


# -- learners' update paths ---------------------------------------------------------------------------
def test_learner_names_cover_the_registry_paths():
    from rds_gym.catalogue import get_method

    for name in LEARNERS:
        if name not in ("bc", *RL_LEARNERS):
            get_method(name)  # every DS learner is a registry name
    assert {"Linear+RDS", "SEDS+RDS", "Linear+LMDS", "GP+CLFDM", "SEDS", "DMP", "bc", "sac-demo"} <= set(
        LEARNERS
    )
    with pytest.raises(ValueError, match="learner"):
        make_learner("nope", LASA, "Angle", 0)


def test_rds_keeps_only_points_missed_by_more_than_c_bar(lasa_spec):
    seg = correction_from_path(_stroke(lasa_spec), lasa_spec.control_dt, lasa_spec)
    none = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=1e9, **FAST_RDS)
    before = none.dataset_size()
    rec = none.update([seg])
    assert isinstance(rec, UpdateRecord)
    assert (rec.points_kept, rec.dataset_size, rec.means) == (0, before, "add_demonstration")
    every = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=0.0, **FAST_RDS)
    rec = every.update([seg])
    assert rec.points_kept == rec.points_offered == seg.n_samples
    assert rec.dataset_size == before + seg.n_samples
    some = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=20.0, **FAST_RDS)
    first = some.update([seg])
    assert 0 < first.points_kept < seg.n_samples
    again = some.update([seg])  # the same points: the GP now predicts them within c̄ nearly everywhere
    assert again.points_kept < first.points_kept
    assert again.dataset_size == first.dataset_size + again.points_kept
    assert (first.env_samples, again.env_samples) == (0, 0)


def test_a_failed_update_leaves_the_learner_unchanged(lasa_spec, monkeypatch):
    from rds_gym.generators.rds import RDS

    learner = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=0.0, **FAST_RDS)
    good = correction_from_path(_stroke(lasa_spec), lasa_spec.control_dt, lasa_spec)
    other = correction_from_path(_stroke(lasa_spec, shift=-10.0), lasa_spec.control_dt, lasa_spec)
    policy, size = learner.policy(), learner.dataset_size()
    x = lasa_spec.demonstrations[0].pos[:5]
    v_before = policy.generator.velocity(x, policy.generator.initial_state(x))
    original = RDS.partial_fit
    calls = []

    def flaky(self, demos, first_point="threshold"):
        calls.append(1)
        if len(calls) == 2:  # the second segment fails after the first was learned
            raise RuntimeError("simulated failure inside partial_fit")
        return original(self, demos, first_point)

    monkeypatch.setattr(RDS, "partial_fit", flaky)
    with pytest.raises(RuntimeError, match="simulated"):
        learner.update([good, other])
    assert learner.policy() is policy and learner.dataset_size() == size and learner.n_updates == 0
    v_after = policy.generator.velocity(x, policy.generator.initial_state(x))
    assert np.array_equal(v_before, v_after)
    with pytest.raises(TypeError, match="not a Demonstration"):
        learner.update([good, np.zeros((3, 2))])
    with pytest.raises(ValueError, match="dim"):
        learner.update([Demonstration.from_positions(np.zeros((4, 3)), 0.1)])
    assert learner.dataset_size() == size
    monkeypatch.setattr(RDS, "partial_fit", original)
    assert learner.update([good, other]).points_kept == good.n_samples + other.n_samples


@pytest.mark.filterwarnings("ignore:SEDS. L-BFGS-B stopped")
@pytest.mark.parametrize(
    ("name", "opts"),
    [("DMP", {}), ("SEDS", {"n_restarts": 1, "max_iter": 30, "n_components": 2})],
)
def test_refit_learners_refit_on_training_and_every_segment(lasa_spec, name, opts):
    learner = make_learner(name, LASA, "Angle", 0, **opts)
    agent = learner.policy()
    n_train = len(agent.train_demos_)
    size = learner.dataset_size()
    seg = correction_from_path(_stroke(lasa_spec), lasa_spec.control_dt, lasa_spec)
    rec = learner.update([seg])
    assert rec.means == "refit" and rec.points_kept == seg.n_samples
    assert rec.dataset_size == size + seg.n_samples and rec.seconds > 0
    assert learner.policy() is not agent and len(learner.policy().train_demos_) == n_train + 1
    seg2 = correction_from_path(_stroke(lasa_spec, shift=-12.0), lasa_spec.control_dt, lasa_spec)
    learner.update([seg2])
    demos = learner.policy().train_demos_
    assert len(demos) == n_train + 2  # training + both segments, never a segment twice
    assert demos[n_train] is seg and demos[n_train + 1] is seg2
    assert agent.train_demos_[:n_train] == demos[:n_train]


def test_bc_aggregates_take_over_pairs(lasa_spec, tmp_path):
    cfg = {"bc": {"epochs": 1, "noisy_copies": 0}}
    learner = make_learner("bc", LASA, "Angle", 0, agent_dir=tmp_path / "bc", refit_epochs=1, config=cfg)
    assert (tmp_path / "bc" / "agent.json").is_file()
    size = learner.dataset_size()
    agent = learner.policy()
    seg = correction_from_path(_stroke(lasa_spec), lasa_spec.control_dt, lasa_spec)
    width = learner.obs.shape[1]
    obs = np.zeros((seg.n_samples, width), dtype=np.float32)
    acts = np.full((seg.n_samples, 2), 0.5, dtype=np.float32)
    rec = learner.update([seg], pairs=[(obs, acts)])
    assert rec.means == "hg-dagger" and rec.points_kept == seg.n_samples
    assert rec.dataset_size == size + seg.n_samples and learner.policy() is not agent
    assert np.array_equal(learner.obs[-seg.n_samples :], obs)
    rec2 = learner.update([seg])  # no pairs (a drawn stroke): built along the segment
    assert rec2.points_kept > 0 and rec2.dataset_size == rec.dataset_size + rec2.points_kept
    before = learner.policy()
    with pytest.raises(ValueError, match="pairs"):
        learner.update([seg], pairs=[(obs[:, :3], acts)])
    assert learner.policy() is before and learner.dataset_size() == rec2.dataset_size


# -- the simulated teacher ----------------------------------------------------------------------------
class _Drift:
    """A scripted arm: a constant action (drifts off any shape), or none (stands still)."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.tile(self.action, (len(observation), 1)), None


@pytest.fixture(scope="module")
def lasa_env():
    import gymnasium as gym

    env = gym.make(LASA, shape="Angle", demos=[0, 1, 2])
    yield env
    env.close()


def test_teacher_takes_over_when_the_arm_strays_and_hands_back_per_the_rule(lasa_env):
    from rds_gym.teach.teacher import DEFAULT_TEACHER as T
    from rds_gym.teach.teacher import teach_episode

    ep = teach_episode(lasa_env, _Drift([0.4, 0.0]), 3, seed=0)
    dt = ep.control_dt
    delta, reaction, settle = T.delta("mm"), round(T.reaction_s / dt), round(T.settle_s / dt)
    assert ep.interventions >= 2  # it drifts off again after each hand-back
    first = ep.take_overs[0]
    strayed = int(np.nonzero(ep.distance > delta)[0][0])
    assert first.trigger == "strayed" and first.start_step == strayed + reaction
    assert not ep.teacher_steps[: first.start_step + 1].any()  # the learner drives until then
    for t in ep.take_overs:
        assert ep.teacher_steps[t.start_step + 1 : t.end_step + 1].all()
        if t.ended_by == "settled":
            assert np.all(ep.distance[t.end_step - settle + 1 : t.end_step + 1] <= delta / 2)
            assert ep.distance[t.end_step - settle] > delta / 2 or t.end_step - settle < t.start_step
        else:
            assert t.ended_by in ("goal", "episode end")
        seg_len = t.end_step - t.start_step + 1
        assert len(t.positions) == seg_len and t.steps == seg_len - 1
    for t, nxt in zip(ep.take_overs, ep.take_overs[1:], strict=False):  # the next one per the same rule
        back = t.end_step + int(np.nonzero(ep.distance[t.end_step :] > delta)[0][0])
        assert nxt.start_step == back + reaction
    assert ep.teacher_seconds == pytest.approx(dt * sum(t.steps for t in ep.take_overs))
    segs = ep.segments(lasa_env.unwrapped.task_spec)
    assert len(segs) == len(ep.pairs()) == ep.interventions
    assert segs[0].t[0] == pytest.approx(first.start_step * dt)


def test_teacher_takes_over_a_stalled_arm(lasa_env):
    from rds_gym.metrics import STALL_SECONDS
    from rds_gym.teach.teacher import DEFAULT_TEACHER as T
    from rds_gym.teach.teacher import teach_episode

    ep = teach_episode(lasa_env, _Drift([0.0, 0.0]), 3, seed=0)
    first = ep.take_overs[0]
    window, reaction = round(STALL_SECONDS / ep.control_dt), round(T.reaction_s / ep.control_dt)
    assert first.trigger == "stalled" and first.start_step == window + reaction
    assert ep.distance[: first.start_step + 1].max() <= T.delta("mm")  # it never strayed: it stood still


def test_teacher_is_deterministic_given_its_seed(lasa_env):
    from rds_gym.teach.teacher import teach_episode

    a = teach_episode(lasa_env, _Drift([0.4, 0.0]), 3, seed=5)
    b = teach_episode(lasa_env, _Drift([0.4, 0.0]), 3, seed=5)
    c = teach_episode(lasa_env, _Drift([0.4, 0.0]), 3, seed=6)
    assert np.array_equal(a.path, b.path) and np.array_equal(a.teacher_steps, b.teacher_steps)
    assert [t.start_step for t in a.take_overs] == [t.start_step for t in b.take_overs]
    assert not np.array_equal(a.path, c.path)  # another seed, other hand noise


def test_offset_intent_joins_the_demonstration():
    from rds_gym.teach.teacher import Intent

    t = np.linspace(0.0, 2.0, 81)
    demo = Demonstration(np.stack([t * 10, 0 * t], 1), np.tile([10.0, 0.0], (81, 1)), t)
    start = np.array([0.0, 20.0])
    intent = Intent.joining(start, demo, 0.5, 0.025)
    assert np.allclose(intent.pos[0], start)
    joined = int(round(0.5 / 0.025))
    assert np.allclose(intent.pos[joined], [5.0, 0.0])  # demo's point 0.5 s in, reached 0.5 s later
    assert np.allclose(intent.pos[-1], demo.pos[-1])
    assert np.allclose(intent.pos[joined:, 1], 0.0)  # then along the demonstration


# -- a session end to end -----------------------------------------------------------------------------
def test_quick_session_end_to_end(tmp_path):
    from rds_gym.teach.session import TARGET_SCORE, SessionPlan, record_path, run_session, write_record
    from rds_gym.teach.summary import load_records, write_summary
    from rds_gym.teach.teacher import TeacherSettings

    plan = SessionPlan(episodes=2, eval_every=2, teacher=TeacherSettings(delta_mm=2.0))  # a strict teacher
    rec = run_session("Linear+RDS", LASA, "Angle", 0, plan, FAST_RDS)
    assert [ev["after_episodes"] for ev in rec["evaluations"]] == [0, 2]
    assert rec["teacher_seconds"] == pytest.approx(sum(e["teacher_seconds"] for e in rec["episodes"]))
    assert rec["interventions"] == sum(e["interventions"] for e in rec["episodes"]) > 0
    assert rec["env_samples"] == 0 and rec["update_errors"] == 0
    floor, ceiling = rec["anchors"]["floor"], rec["anchors"]["ceiling"]
    assert ceiling < floor
    for ev in rec["evaluations"]:
        assert len(ev["episodes"]) == 6
        for e in ev["episodes"]:
            assert e["score"] == pytest.approx((floor - e["sea"]) / (floor - ceiling))
        assert ev["stable"] == (not any(e["stalled"] or e["diverged"] for e in ev["episodes"]))
    reached = rec["seconds_to_target"]
    ok = [ev for ev in rec["evaluations"] if ev["stable"] and ev["score"] >= TARGET_SCORE]
    assert reached == (ok[0]["teacher_seconds"] if ok else None)
    path = write_record(record_path(tmp_path, LASA, "Angle", "Linear+RDS", 0), rec)
    assert load_records(tmp_path)[0]["learner"] == "Linear+RDS" and path.is_file()
    summary = write_summary(tmp_path, "rds-gym teach --quick").read_text()
    assert "| Linear+RDS |" in summary and "rds-gym teach --quick" in summary
    assert (tmp_path / "sessions.csv").read_text().count("\n") == 2
    assert (tmp_path / "paths_Angle.png").is_file()


def test_a_grid_refuses_sessions_recorded_under_another_plan(tmp_path):
    # A rerun skips recorded sessions: one of another plan (here K = 2) would be tabled as this grid's.
    from rds_gym.teach.command import run_grid
    from rds_gym.teach.session import SessionPlan, record_path, write_record
    from rds_gym.validation import UsageError

    quick = SessionPlan(episodes=2, eval_every=2)
    path = record_path(tmp_path, LASA, "Angle", "DMP", 0)
    rec = {"plan": {"episodes": 2, "eval_every": 2, "teacher": asdict(quick.teacher)}}
    write_record(path, rec)
    before = path.read_bytes()
    with pytest.raises(UsageError, match="DMP__seed0.json was run with the plan.*use another --out"):
        run_grid(tmp_path, [(LASA, "Angle", 0, "DMP")], SessionPlan(), None)
    assert path.read_bytes() == before and not (tmp_path / "summary.md").exists()


def _record(learner, shape, seed, to_target, before, after, env_samples=0, fit_env_samples=0):
    ev = {"success": 1.0, "stall_rate": 0.0}
    return {
        "env_id": LASA, "learner": learner, "shape": shape, "seed": seed, "teacher_seconds": 3.0,
        "interventions": 2, "update_seconds": 0.1, "env_samples": env_samples,
        "fit_env_samples": fit_env_samples, "unstable_evaluations": 0, "seconds_to_target": to_target,
        "evaluations": [{**ev, "score": before}, {**ev, "score": after}],
    }  # fmt: skip


def test_the_least_teacher_time_line_reads_the_table():
    from rds_gym.teach.summary import least_teacher_time

    recs = [_record("A", s, k, 2.0 + k, 0.5, 0.95) for s in ("Angle", "Snake") for k in range(3)]
    recs += [
        _record("B", s, k, 5.0 if s == "Angle" else None, 0.3, 0.8)
        for s in ("Angle", "Snake")
        for k in range(3)
    ]
    recs += [_record("C", s, k, None, 0.1, 0.2) for s in ("Angle", "Snake") for k in range(3)]
    recs += [
        _record("sac-demo", s, k, None, 0.1, 0.3, 20000, 52000) for s in ("Angle", "Snake") for k in range(3)
    ]
    (text,) = [line for line in least_teacher_time(recs) if line.startswith(f"- {LASA}")]
    assert "A reaches the target with the least teacher time: median 3.00 s" in text
    assert "reached in 6/6 (score before teaching 0.50)" in text
    assert "The next, B: median not reached, reached in 3/6." in text  # 3 of 6: the median is not reached
    assert "Never reached: sac-demo, C." in text  # in the table's order (the higher final score first)
    assert "sac-demo spent 52000 environment samples fitting and 20000 in its updates" in text
    assert "reached the target in 0/6" in text
