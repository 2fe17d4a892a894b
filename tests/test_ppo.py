"""PPO baselines: wiring (train -> save -> load -> predict -> evaluate on the plain env) and bad input.

The short trainings prove the plumbing, not learning: a few thousand steps cannot teach PPO the task.
What is checked against independent truth: the residual action is the linear DS's command plus the
scaled correction (computed here from ``-3 x / max_speed``); the shaping term telescopes to
``Phi(end) - Phi(start)`` at ``gamma = 1``; the BC teacher follows the base DS outside the
demonstration; the behaviour-cloned policy, before any PPO step, reaches the goal from the three
training starts; a saved-and-loaded agent scores exactly what the live one scored.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml  # type: ignore[import-untyped]
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy

import rds_gym  # noqa: F401
from rds_gym.agents.bc import teacher_action
from rds_gym.agents.config import CONFIG_DIR, algo_parameters
from rds_gym.agents.episodes import evaluate_starts, evaluation_starts, summarize
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import TrainResult, plain_env, train
from rds_gym.agents.variant import PPO_VARIANTS, REGISTRY, get_variant, variant_names
from rds_gym.agents.wrappers import PotentialShaping, ResidualDSAction
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs import task_spec

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
FAST = {"n_envs": 2, "n_steps": 256, "batch_size": 128, "n_epochs": 2}
"""A small rollout so that a 1024-step training does 2 PPO updates."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, TrainResult]:
    """One short training per variant on Sshape (shared by the wiring tests)."""
    out = tmp_path_factory.mktemp("ppo")
    cfg: dict[str, dict] = {
        "ppo": FAST,
        "residual-ppo": FAST,
        "bc-ppo": {**FAST, "bc": {"value_warmup_steps": 512}},  # BC itself as configured (~4200 steps)
        "bc-ppo-kl": {**FAST, "bc": {"value_warmup_steps": 512}},
    }
    budget = {"ppo": 2048, "residual-ppo": 2048, "bc-ppo": 6000, "bc-ppo-kl": 6000}
    return {
        v: train(v, LASA, "Sshape", budget[v], 0, out / v, config=cfg[v], eval_freq=10**6)
        for v in PPO_VARIANTS
    }


@pytest.mark.parametrize("variant", PPO_VARIANTS)
def test_train_save_load_predict_evaluate(trained: dict[str, TrainResult], variant: str) -> None:
    result = trained[variant]
    assert result.env_steps >= (6000 if variant.startswith("bc-ppo") else 2048)
    assert result.wall_clock_s > 0
    for name in ("agent.json", "model.zip", "normalization.npz", "curve.csv", "config.json"):
        assert (result.path / name).is_file(), name
    assert result.curve[0]["ppo_steps"] == 0 and result.curve[-1]["env_steps"] == result.env_steps
    agent = LearnedAgent.load(result.path)
    assert (agent.env_id, agent.shape, agent.variant, agent.seed) == (LASA, "Sshape", variant, 0)
    assert agent.obs_normalizer is not None
    env = plain_env(LASA, "Sshape", agent.observation_kwargs)  # the reference it observes
    try:
        # A reloaded agent scores exactly what the live one scored at the end of training.
        outcomes = evaluate_starts(agent, env, evaluation_starts(task_spec(env)))
        assert summarize(outcomes)["train_sea"] == pytest.approx(result.curve[-1]["train_sea"], rel=1e-9)
        obs, _ = env.reset(seed=0, options={"demo": 0})
        single, _ = agent.predict(obs)
        batch, _ = agent.predict(np.stack([obs, obs]))
        assert single.shape == (2,) and batch.shape == (2, 2)
        np.testing.assert_allclose(batch[0], single, atol=1e-6)  # batched matmul rounds differently
        assert np.all(np.abs(single) <= 1.0)
        mean_return, _ = evaluate_policy(agent, env, n_eval_episodes=1, deterministic=True, warn=False)  # type: ignore[arg-type]
        assert np.isfinite(mean_return)
    finally:
        env.close()


def test_the_ppo_baselines_are_one_list_of_registered_ppo_variants() -> None:
    homes = {"rds_gym.agents.ppo", "rds_gym.agents.bc_ppo", "rds_gym.agents.residual_ppo"}
    assert PPO_VARIANTS == tuple(n for n in variant_names() if REGISTRY[n].split(":")[0] in homes)
    assert {get_variant(n).algo_name for n in PPO_VARIANTS} == {"PPO"}
    from rds_gym.bench import QUICK

    assert QUICK.learned_variants is not None and set(QUICK.learned_variants) <= {*PPO_VARIANTS, "bc"}


def test_saved_agent_refuses_other_tasks(trained: dict[str, TrainResult]) -> None:
    agent = LearnedAgent.load(trained["ppo"].path)
    agent.check_compatible(LASA, "Sshape")
    with pytest.raises(ValueError, match="trained on rds_gym/LasaDraw-v0 shape='Sshape'"):
        agent.check_compatible(LASA, "GShape")
    with pytest.raises(ValueError, match="cannot act in rds_gym/JointReshape-v0"):
        agent.check_compatible(JOINT, None)
    with pytest.raises(ValueError, match="observation must have shape"):
        agent.predict(np.zeros(7))
    with pytest.raises(ValueError, match="NaN"):
        agent.predict(np.full(agent.n_obs, np.nan))


def test_residual_action_is_ds_plus_scaled_correction(trained: dict[str, TrainResult]) -> None:
    agent = LearnedAgent.load(trained["residual-ppo"].path)
    rng = np.random.default_rng(1)
    n_ref = agent.n_obs - 5  # the observed reference points after position, velocity and phase
    obs = np.concatenate(
        [
            rng.uniform(-50, 50, (20, 2)), rng.uniform(-30, 30, (20, 2)), rng.uniform(0, 1, (20, 1)),
            rng.uniform(-20, 20, (20, n_ref)),
        ],
        1,
    )  # fmt: skip
    assert agent.obs_normalizer is not None
    net_obs = np.asarray(agent.obs_normalizer.normalize_obs(obs), dtype=np.float32)
    correction, _ = agent.model.predict(net_obs, deterministic=True)
    # the configured residual: the base command clipped first, correction scale 1
    base = np.clip(-3.0 * obs[:, :2] / 100.0, -1, 1)
    expected = np.clip(base + 1.0 * np.clip(correction, -1, 1), -1, 1)
    actions, _ = agent.predict(obs)
    np.testing.assert_allclose(actions, expected, atol=1e-6)


def test_bc_policy_before_ppo_reaches_the_goal(trained: dict[str, TrainResult]) -> None:
    # Row 0 of the curve is the behaviour-cloned policy, evaluated before any PPO update. Measured at
    # seed 0 with the configured BC: SEA ~190 mm² from the training starts (the teacher: ~95-155).
    first = trained["bc-ppo"].curve[0]
    assert first["ppo_steps"] == 0
    assert first["train_success"] == 1.0
    assert 80.0 < first["train_sea"] < 500.0
    meta = json.loads((trained["bc-ppo"].path / "agent.json").read_text())
    assert meta["bc"]["pairs"] == meta["bc"]["demo_steps"] > 0


def test_bc_ppo_kl_is_bc_ppo_plus_the_anchor(trained: dict[str, TrainResult]) -> None:
    # Same seed, same config entries, same cloning: the two start from the same cloned policy.
    assert trained["bc-ppo-kl"].curve[0]["train_sea"] == trained["bc-ppo"].curve[0]["train_sea"]
    meta = json.loads((trained["bc-ppo-kl"].path / "agent.json").read_text())
    assert meta["anchor"] == {"beta": 1.0} and "anchor" not in json.loads(
        (trained["bc-ppo"].path / "agent.json").read_text()
    )
    with pytest.raises(ValueError, match="bc-ppo-kl cannot be resumed"):
        train(
            "bc-ppo-kl",
            LASA,
            "Sshape",
            100,
            0,
            trained["bc-ppo-kl"].path,
            resume_from=trained["bc-ppo-kl"].path,
        )


def test_residual_wrapper_with_zero_correction_is_the_linear_ds() -> None:
    plain = gym.make(LASA, shape="Angle")
    wrapped = ResidualDSAction(gym.make(LASA, shape="Angle"), gain=3.0, scale=0.5)
    try:
        obs_p, _ = plain.reset(seed=0, options={"demo": 1})
        obs_w, _ = wrapped.reset(seed=0, options={"demo": 1})
        for _ in range(40):
            a = np.clip(-3.0 * obs_p[:2].astype(float) / 100.0, -1, 1)
            obs_p, r_p, term_p, _, _ = plain.step(a)
            obs_w, r_w, term_w, _, _ = wrapped.step(np.zeros(2))
            np.testing.assert_allclose(obs_w, obs_p, atol=1e-5)
            assert r_w == pytest.approx(r_p, abs=1e-6)
            if term_p:
                break
    finally:
        plain.close()
        wrapped.close()


@pytest.mark.parametrize("tracking_weight", [0.0, 2.0])
def test_potential_shaping_telescopes_at_gamma_one(tracking_weight: float) -> None:
    # At gamma = 1 the shaping terms of an episode sum to Phi(end) - Phi(start); the reference point
    # is the env's own aligned reference (info["reference"] at the episode's end), not the wrapper's.
    env = PotentialShaping(
        gym.make(LASA, shape="Sshape", max_steps=60), gamma=1.0, weight=2.0, tracking_weight=tracking_weight
    )
    try:
        obs, info = env.reset(seed=0, options={"demo": 2})
        x0, d0, shaping, plain, reward = obs[:2].astype(float), info["distance_to_goal"], 0.0, 0.0, 0.0
        rng = np.random.default_rng(0)
        while True:
            obs, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
            shaping, plain, reward = shaping + info["shaping"], plain + info["env_reward"], reward + r
            if terminated or truncated:
                break
        assert not terminated
        ref = info["reference"]

        def phi(d: float, x: np.ndarray, r: np.ndarray) -> float:
            return -(2.0 * d + tracking_weight * float(np.linalg.norm(x - r))) / 10.0

        expected = phi(info["distance_to_goal"], obs[:2].astype(float), ref[-1]) - phi(d0, x0, ref[0])
        assert shaping == pytest.approx(expected, rel=1e-6)
        assert reward == pytest.approx(plain + shaping, rel=1e-9)
    finally:
        env.close()


@pytest.mark.parametrize("terminal", ["zero", "state"])
def test_potential_shaping_at_the_goal(terminal: str) -> None:
    # The linear DS reaches the goal: the shaping sums to Phi(s_T) - Phi(s_0) at gamma = 1, with
    # Phi(s_T) = 0 ("zero", Ng et al.'s absorbing state) or the terminal state's own ("state").
    env = PotentialShaping(
        gym.make(LASA, shape="Sshape"), gamma=1.0, weight=1.0, tracking_weight=2.0, terminal=terminal
    )
    try:
        obs, info = env.reset(seed=0, options={"demo": 0})
        x0, d0, shaping = obs[:2].astype(float), info["distance_to_goal"], 0.0
        while True:
            obs, _, terminated, truncated, info = env.step(np.clip(-3.0 * obs[:2].astype(float) / 100, -1, 1))
            shaping += info["shaping"]
            if terminated or truncated:
                break
        assert terminated
        ref = info["reference"]

        def phi(d: float, x: np.ndarray, r: np.ndarray) -> float:
            return -(d + 2.0 * float(np.linalg.norm(x - r))) / 10.0

        end = 0.0 if terminal == "zero" else phi(info["distance_to_goal"], obs[:2].astype(float), ref[-1])
        assert shaping == pytest.approx(end - phi(d0, x0, ref[0]), rel=1e-6)
        # The env ends an episode only once the reference has ended, at the goal: the terminal state's
        # potential is then that of a point within the 1 mm tolerance of both (|end| <= 3 / 10).
        assert end == 0.0 or -0.3 <= end < 0.0
    finally:
        env.close()


def test_teacher_tracks_the_demonstration_then_follows_the_base_ds() -> None:
    t = np.linspace(0.0, 1.0, 101)
    demo = Demonstration(
        pos=np.stack([10 * (1 - t), np.zeros_like(t)], 1),
        vel=np.stack([-10 * np.ones_like(t), 0 * t], 1),
        t=t,
    )
    env = gym.make(LASA, shape="Sshape")
    try:
        spec = task_spec(env)
        # inside: feed-forward -10 mm/s plus K = 5 times the gap to where the demo is one step later
        x = np.array([10.0, 1.0])
        a = teacher_action(demo, 0.0, x, spec, tracking_gain=5.0)
        xd = np.array([10 * (1 - spec.control_dt), 0.0])
        np.testing.assert_allclose(a, (np.array([-10.0, 0.0]) + 5.0 * (xd - x)) / 100.0)
        # after the demonstration: xdot = -3 x, in action units
        np.testing.assert_allclose(teacher_action(demo, 1.5, np.array([4.0, -2.0]), spec, 5.0), [-0.12, 0.06])
        np.testing.assert_allclose(teacher_action(demo, 1.5, np.array([50.0, 0.0]), spec, 5.0), [-1.0, 0.0])
    finally:
        env.close()


def test_joint_reshape_wiring(tmp_path: Path) -> None:
    cfg = {"n_envs": 1, "n_steps": 256, "batch_size": 128, "n_epochs": 1}
    result = train("residual-ppo", JOINT, None, 256, 3, tmp_path / "j", config=cfg)
    agent = LearnedAgent.load(result.path)
    assert (agent.env_id, agent.shape) == (JOINT, None)
    env = plain_env(JOINT, None)
    try:
        starts = [(i, "seen") for i in (0, 1, 2)] + [(i, "held-out") for i in (3, 4, 5, 6)]
        assert len(result.curve) >= 2 and evaluation_starts(task_spec(env)) == starts
    finally:
        env.close()
    with pytest.raises(ValueError, match="cannot act"):
        agent.check_compatible(LASA, "Sshape")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"variant": "no-such-agent"}, ValueError, "unknown variant 'no-such-agent'"),
        ({"env_id": "CartPole-v1"}, ValueError, "unknown env_id"),
        ({"timesteps": 0}, ValueError, "timesteps must be an integer >= 1"),
        ({"timesteps": -5}, ValueError, "timesteps"),
        ({"timesteps": "1000"}, TypeError, "timesteps must be an integer"),
        ({"timesteps": 10.5}, TypeError, "timesteps"),
        ({"seed": -1}, ValueError, "seed"),
        ({"shape": "NoSuchShape"}, ValueError, "unknown shape"),
        ({"shape": 3}, TypeError, "shape must be a string"),
        ({"env_id": JOINT, "shape": "Sshape"}, ValueError, "shape is only for"),
        ({"eval_freq": 0}, ValueError, "eval_freq"),
        ({"config": {"n_stepz": 64}}, ValueError, r"unknown config keys \['n_stepz'\]"),
        ({"config": {"n_steps": 0}}, ValueError, "n_steps"),
        ({"config": {"learning_rate": -1e-3}}, ValueError, "learning_rate"),
        ({"config": {"learning_rate": "3e-4"}}, TypeError, "learning_rate"),
        ({"config": {"seed": 3}}, ValueError, "set by train"),
        ({"config": {"policy_kwargs": "dict(net_arch=[64"}}, ValueError, "policy_kwargs"),
        ({"config": {"bc": {}}}, ValueError, r"unknown config keys \['bc'\]"),
        ({"config": {"env_wrapper": ["no.such.Wrapper"]}}, ValueError, "unknown env_wrapper"),
        (
            {"config": {"env_wrapper": [{"rds_gym.agents.wrappers.PotentialShaping": {"gamma": 0.9}}]}},
            ValueError,
            "must equal the learner's gamma",
        ),
        (
            {"config": {"env_wrapper": [{"rds_gym.agents.wrappers.ResidualDSAction": {}}]}},
            ValueError,
            "must not use ResidualDSAction",
        ),
        ({"variant": "residual-ppo", "config": {"env_wrapper": None}}, ValueError, "needs exactly one"),
        ({"variant": "bc-ppo", "config": {"bc": {"epoch": 3}}}, ValueError, r"unknown bc keys \['epoch'\]"),
        ({"variant": "bc-ppo", "timesteps": 500}, ValueError, "leaves no PPO steps"),
        ({"config": "gamma=0.9"}, TypeError, "config must be a dict"),
        ({"base_config": [("gamma", 0.9)]}, TypeError, "base_config must be a dict"),
        ({"base_config": {"policy": "MlpPolicy", "gamma": 1.5}}, ValueError, "gamma"),
        ({"progress_bar": "yes"}, TypeError, "progress_bar"),
    ],
)
def test_bad_input_is_refused(tmp_path: Path, kwargs: dict, error: type, match: str) -> None:
    args = {
        "variant": "ppo",
        "env_id": LASA,
        "shape": "Sshape",
        "timesteps": 1000,
        "seed": 0,
        "out": tmp_path,
    }
    with pytest.raises(error, match=match):
        train(**{**args, **kwargs})


def test_load_refuses_missing_or_foreign_directories(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no saved learned agent"):
        LearnedAgent.load(tmp_path)
    (tmp_path / "agent.json").write_text(json.dumps({"format_version": 99}))
    with pytest.raises(ValueError, match="format_version"):
        LearnedAgent.load(tmp_path)


@pytest.mark.parametrize("variant", PPO_VARIANTS)
def test_configs_resolve_and_are_zoo_format(variant: str) -> None:
    from rds_gym.agents.config import ZOO_KEYS
    from rds_gym.agents.variant import get_variant

    v = get_variant(variant)
    for env_id in (LASA, JOINT):
        cfg = v.load_config(env_id)
        v.plan(cfg)  # every entry must be valid for train()
        assert cfg["policy"] == "MlpPolicy" and cfg["n_timesteps"] >= 200_000
    # every entry keyed by an env id holds only the zoo's keys and PPO's arguments (bc-ppo's own
    # settings sit in a top-level table the zoo never reads)
    table = yaml.safe_load((CONFIG_DIR / v.config_file).read_text())
    for key, entry in table.items():
        if key.startswith("rds_gym/"):
            assert set(entry) <= set(ZOO_KEYS) | set(algo_parameters(PPO)), key
            assert isinstance(entry["policy_kwargs"], str)  # the zoo reads it as a Python expression


@pytest.mark.parametrize("variant", variant_names())
def test_every_config_file_keeps_rds_gym_sections_out_of_the_zoo_entries(variant: str) -> None:
    from rds_gym.agents.config import ZOO_KEYS, section_table
    from rds_gym.agents.variant import get_variant

    v = get_variant(variant)
    if v.algo_name == "TQC":
        pytest.importorskip("sb3_contrib")
    table = yaml.safe_load((CONFIG_DIR / v.config_file).read_text())
    allowed = set(ZOO_KEYS) | set(algo_parameters(v.algo))
    tables = {section_table(name) for name in v.sections}
    # a file read by several variants (bc-ppo and bc-ppo-kl) also holds the others' sections
    sharing = [get_variant(n) for n in variant_names() if get_variant(n).config_file == v.config_file]
    for key, entry in table.items():
        if key in {section_table(name) for other in sharing for name in other.sections}:
            continue
        assert key.startswith("rds_gym/") or key == "default", key
        assert set(entry) <= allowed, (key, sorted(set(entry) - allowed))
    assert set(table) >= tables
    # ...and rds-gym's loading puts them back: the section is the table's, for every env the file has
    for env_id in (e for e in (LASA, JOINT) if e in table):
        cfg = v.load_config(env_id)
        for name in v.sections:
            own = table[section_table(name)]
            assert cfg[name] == own.get(env_id, own.get("default"))
        v.plan(cfg)


def test_an_entrys_own_section_overrides_the_table(tmp_path: Path) -> None:
    from rds_gym.agents.config import load_entry

    file = tmp_path / "c.yml"
    file.write_text(
        "default: {n_envs: 1, bc: {epochs: 3}}\n"
        "rds_gym_bc: {default: {epochs: 1, batch_size: 8}, rds_gym/LasaDraw-v0: {epochs: 2}}\n"
    )
    assert load_entry(file, LASA, ("bc",))["bc"] == {"epochs": 3}  # the env's table item, then the entry
    assert load_entry(file, JOINT, ("bc",))["bc"] == {"epochs": 3, "batch_size": 8}
    assert "rds_gym_bc" not in load_entry(file, LASA, ("bc",)) and load_entry(file, LASA)["bc"] == {
        "epochs": 3
    }
    file.write_text("default: {n_envs: 1}\nrds_gym_bc: [1, 2]\n")
    with pytest.raises(ValueError, match="rds_gym_bc must map environment ids"):
        load_entry(file, LASA, ("bc",))
    file.write_text("default: {n_envs: 1}\nrds_gym_bc: {default: 3}\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        load_entry(file, LASA, ("bc",))


# -- saved agents: nothing executed, nothing lost, strict predict ------------------------------------
TINY = {"n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 64-step ppo agent (untrained: only its files matter here)."""
    out = tmp_path_factory.mktemp("tiny") / "agent"
    train("ppo", LASA, "Angle", 64, 0, out, config=TINY, eval_starts="none")
    return out


class _Payload:
    """Unpickling this creates ``target``: proof that the file's code ran."""

    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self) -> tuple:
        return (open, (str(self.target), "w"))


def _copy_agent(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("best", "checkpoints", "tb"))
    return dst


def _inject(model_zip: Path, key: str, payload: object) -> None:
    """Replace (or add) ``key`` in the SB3 archive's data by a cloudpickle entry holding ``payload``."""
    import base64
    import pickle
    import zipfile

    with zipfile.ZipFile(model_zip) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(members["data"])
    data[key] = {":type:": "<class 'x'>", ":serialized:": base64.b64encode(pickle.dumps(payload)).decode()}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model_zip, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)


def test_saved_archive_holds_only_entries_the_loader_rebuilds(tiny: Path) -> None:
    from rds_gym.agents.files import REBUILT_ENTRIES, serialized_entries

    entries = serialized_entries(tiny / "model.zip")
    assert entries and set(entries) <= set(REBUILT_ENTRIES), entries
    assert not (tiny / "vecnormalize.pkl").exists() and (tiny / "normalization.npz").is_file()


@pytest.mark.parametrize("key", ["policy_class", "observation_space", "lr_schedule", "clip_range"])
def test_pickled_payload_in_a_rebuilt_entry_never_runs(tiny: Path, tmp_path: Path, key: str) -> None:
    agent_dir = _copy_agent(tiny, tmp_path / "a")
    target = tmp_path / "pwned"
    _inject(agent_dir / "model.zip", key, _Payload(target))
    agent = LearnedAgent.load(agent_dir)  # the entry is rebuilt from the config, never unpickled
    assert not target.exists()
    obs = np.zeros(agent.n_obs)
    np.testing.assert_array_equal(agent.predict(obs)[0], LearnedAgent.load(tiny).predict(obs)[0])


def test_unknown_pickled_entry_is_refused_unless_trusted(tiny: Path, tmp_path: Path) -> None:
    from rds_gym.agents.files import UnsafeAgentError

    agent_dir = _copy_agent(tiny, tmp_path / "a")
    target = tmp_path / "pwned"
    _inject(agent_dir / "model.zip", "evil", _Payload(target))
    with pytest.raises(UnsafeAgentError, match="evil.*trust=True"):
        LearnedAgent.load(agent_dir)
    assert not target.exists()
    LearnedAgent.load(agent_dir, trust=True)  # the user vouches for it: SB3 unpickles, the payload runs
    assert target.exists()


def test_vecnormalize_pickle_is_read_without_running_it(tiny: Path, tmp_path: Path) -> None:
    import pickle

    from stable_baselines3.common.env_util import make_vec_env

    from rds_gym.agents.files import UnsafeAgentError, read_vecnormalize_pickle

    # A real SB3 pickle (what rl-baselines3-zoo writes) gives the same statistics as the npz file.
    agent = LearnedAgent.load(tiny)
    assert agent.normalizer is not None
    venv = make_vec_env(LASA, n_envs=1, env_kwargs={"shape": "Angle", **agent.observation_kwargs})
    try:
        vn = agent.normalizer.to_vecnormalize(venv)
        vn.save(str(tmp_path / "vecnormalize.pkl"))
    finally:
        venv.close()
    stats = read_vecnormalize_pickle(tmp_path / "vecnormalize.pkl")
    np.testing.assert_array_equal(stats.obs_mean, agent.normalizer.obs_mean)
    np.testing.assert_array_equal(stats.obs_var, agent.normalizer.obs_var)
    # ... and a first-layout agent directory whose vecnormalize.pkl carries a payload is refused.
    legacy = _copy_agent(tiny, tmp_path / "legacy")
    (legacy / "normalization.npz").unlink()
    meta = json.loads((legacy / "agent.json").read_text())
    (legacy / "agent.json").write_text(json.dumps({**meta, "format_version": 1}))
    target = tmp_path / "pwned"
    (legacy / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(target)))
    with pytest.raises(UnsafeAgentError, match="io.open, which loading it would run"):
        LearnedAgent.load(legacy)
    assert not target.exists()
    (legacy / "vecnormalize.pkl").write_bytes(pickle.dumps({"obs_rms": _Payload(target)}))
    with pytest.raises(UnsafeAgentError):
        LearnedAgent.load(legacy)
    assert not target.exists()
    # the npz statistics replaced by a pickle: refused as a malformed file, nothing runs
    forged = _copy_agent(tiny, tmp_path / "forged")
    (forged / "normalization.npz").write_bytes(pickle.dumps(_Payload(target)))
    with pytest.raises(ValueError):
        LearnedAgent.load(forged)
    assert not target.exists()


def test_save_over_an_agent_on_a_full_disk_keeps_the_old_one(tiny: Path, tmp_path: Path, monkeypatch) -> None:
    import errno
    import os

    import rds_gym.agents.files as files

    agent_dir = _copy_agent(tiny, tmp_path / "a")
    before = {p.name: p.read_bytes() for p in agent_dir.iterdir() if p.is_file()}
    agent = LearnedAgent.load(agent_dir)
    real_fdopen = os.fdopen

    class FullDisk:
        """Writes the first 3000 bytes of each file, then fails as a full disk does."""

        def __init__(self, fh) -> None:  # noqa: ANN001
            self.fh = fh

        def __enter__(self) -> FullDisk:
            return self

        def __exit__(self, *exc: object) -> None:
            self.fh.close()

        def write(self, data: bytes) -> int:
            self.fh.write(data[:3000])
            self.fh.flush()
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fdopen", lambda fd, mode: FullDisk(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="No space left"):
        agent.save(agent_dir)
    monkeypatch.undo()
    after = {p.name: p.read_bytes() for p in agent_dir.iterdir() if p.is_file()}
    assert after == before  # byte for byte, and no temporary file left behind
    LearnedAgent.load(agent_dir)


def test_predict_rejects_other_environments_and_misuse(tiny: Path) -> None:
    agent = LearnedAgent.load(tiny)
    n = agent.n_obs
    for bad in (np.zeros(n + 2), np.zeros(2), np.zeros((3, n + 2)), np.zeros((2, 2, n))):
        with pytest.raises(ValueError, match=rf"observation must have shape \({n},\) or \(N, {n}\)"):
            agent.predict(bad)
    with pytest.raises(TypeError, match="episode_start"):
        agent.predict(np.zeros(n), episode_start="yes")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="episode_start"):
        agent.predict(np.zeros((2, n)), episode_start=np.ones(3, bool))
    with pytest.raises(ValueError, match="state must be None"):
        agent.predict(np.zeros(n), state=np.zeros(2))
    actions, state = agent.predict(np.zeros((2, n)), episode_start=np.array([True, False]))
    assert actions.shape == (2, 2) and state is None


def test_agent_files_are_refused_by_kind(tiny: Path, tmp_path: Path) -> None:
    import os

    from rds_gym.agents.files import AgentFileError
    from rds_gym.validation import NotRegularFileError

    no_env = _copy_agent(tiny, tmp_path / "no_env")
    meta = json.loads((no_env / "agent.json").read_text())
    del meta["env_id"]
    (no_env / "agent.json").write_text(json.dumps(meta))
    with pytest.raises(AgentFileError, match="no 'env_id'"):
        LearnedAgent.load(no_env)
    fifo_dir = tmp_path / "fifo"
    fifo_dir.mkdir()
    os.mkfifo(fifo_dir / "agent.json")
    with pytest.raises(NotRegularFileError, match="not a regular file"):
        LearnedAgent.load(fifo_dir)  # returns at once: the FIFO is never opened
    ds_file = tmp_path / "agent.npz"
    ds_file.write_bytes(b"x")
    with pytest.raises(AgentFileError, match="DS agent file"):
        LearnedAgent.load(ds_file)


def test_load_agent_dispatches_and_names_its_errors(tiny: Path, tmp_path: Path) -> None:
    import os

    from rds_gym.agents.files import AgentFileError, ObsNormalization
    from rds_gym.agents.learned import LearnedAgent
    from rds_gym.agents.loading import load_agent
    from rds_gym.validation import NotRegularFileError

    assert isinstance(load_agent(tiny), LearnedAgent)
    assert load_agent(tiny / "agent.json", env_id=LASA, shape="Angle").shape == "Angle"
    with pytest.raises(ValueError, match="cannot act in rds_gym/LasaDraw-v0 shape='GShape'"):
        load_agent(tiny, env_id=LASA, shape="GShape")
    with pytest.raises(ValueError, match="needs a shape"):
        load_agent("Linear+RDS", env_id=LASA)
    with pytest.raises(ValueError, match="needs the task"):
        load_agent("Linear+RDS")
    with pytest.raises(FileNotFoundError, match="neither a registered method"):
        load_agent(tmp_path / "nothing")
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(NotRegularFileError, match="FIFO"):
        load_agent(tmp_path / "fifo")
    (tmp_path / "empty").mkdir()
    with pytest.raises(AgentFileError, match="holds no agent"):
        load_agent(tmp_path / "empty")
    with pytest.raises(AgentFileError, match="'ObsNormalization' model, not a DS agent"):
        load_agent(tiny / "normalization.npz")
    assert isinstance(ObsNormalization.load(tiny / "normalization.npz"), ObsNormalization)
    (tmp_path / "x.txt").write_text("x")
    with pytest.raises(AgentFileError, match="is not an agent"):
        load_agent(tmp_path / "x.txt")


def test_cli_evaluates_a_saved_agent_in_its_own_task(tiny: Path, capsys: pytest.CaptureFixture) -> None:
    from rds_gym import cli

    code = cli.main(["evaluate", "--agent", str(tiny), "--episodes", "1"])
    out, err = capsys.readouterr()
    assert code == 0 and "on rds_gym/LasaDraw-v0 Angle" in out, err
    assert cli.main(["evaluate", "--agent", "Linear+RDS"]) == 2
    assert "needs --shape" in capsys.readouterr().err
    assert cli.main(["evaluate", "--agent", str(tiny), "--shape", "GShape"]) == 2
    assert "cannot act" in capsys.readouterr().err


def test_train_records_what_ran_and_resumes(tiny: Path, tmp_path: Path) -> None:
    cfg = json.loads((tiny / "config.json").read_text())
    assert cfg["n_timesteps"] == 64 and cfg["n_steps"] == 64  # what ran, not the YAML's 300 000
    meta = json.loads((tiny / "agent.json").read_text())
    assert meta["env_steps"] == 64 and meta["shape"] == "Angle"
    more = train(
        "ppo", LASA, None, 64, 1, tmp_path / "more", resume_from=tiny, eval_starts="none", save_freq=64
    )
    agent = LearnedAgent.load(more.path)
    assert (
        agent.meta["env_steps"] == more.env_steps == 128 and agent.meta["continued_from"]["env_steps"] == 64
    )
    assert (more.path / "checkpoints" / "steps_128" / "model.zip").is_file()
    assert more.curve == [] and not (more.path / "best").exists()  # eval_starts="none"


# -- rl-baselines3-zoo as a client ---------------------------------------------------------------------
ZOO_FAST = {
    "ppo": ["n_envs:1", "n_steps:128", "batch_size:64", "n_epochs:1"],
    # off-policy: gradient steps from step 64 on, a small buffer
    "sac": ["n_envs:1", "batch_size:64", "learning_starts:64", "buffer_size:1000"],
    "tqc": ["n_envs:1", "batch_size:64", "learning_starts:64", "buffer_size:1000"],
}


def _zoo_train(
    tmp_path: Path,
    conf: Path,
    env_id: str,
    env_kwargs: list[str],
    algo: str = "ppo",
    in_process: bool = False,
) -> Path:
    """``python -m rl_zoo3.train`` for 256 steps (in this process: ``rl_zoo3.train.train()``); returns
    the run folder."""
    import os
    import subprocess
    import sys

    pytest.importorskip("rl_zoo3")
    args = [
        "--algo", algo, "--env", env_id, "--gym-packages", "rds_gym", "--conf-file", str(conf), "-n", "256",
        "--hyperparams", *ZOO_FAST[algo], "-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "0",
        "--log-interval", "-1", "--vec-env", "dummy", "--device", "cpu",
    ]  # fmt: skip
    if env_kwargs:
        args += ["--env-kwargs", *env_kwargs]
    if in_process:
        import torch
        from rl_zoo3.train import train as zoo_train

        threads = torch.get_num_threads()
        old = sys.argv
        sys.argv = ["rl_zoo3.train", *args]
        try:
            zoo_train()
        finally:
            sys.argv = old
            torch.set_num_threads(threads)
    else:
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        cmd = [sys.executable, "-m", "rl_zoo3.train", *args]
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900, check=False)
        assert done.returncode == 0, done.stderr[-3000:]
    return tmp_path / "logs" / algo / f"{env_id.replace('/', '-')}_1"


def test_a_zoo_off_policy_run_has_its_pickled_entries_rebuilt_from_its_config() -> None:
    from stable_baselines3 import SAC

    from rds_gym.agents.loading import _off_policy_entries

    box = gym.spaces.Box(-1.0, 1.0, (3,))
    assert _off_policy_entries(PPO, {"gamma": 0.99}, box) == {}
    expected = {"replay_buffer_class": None, "target_entropy": -3.0}  # "auto": -dim(A)
    assert _off_policy_entries(SAC, {"train_freq": 4}, box) == expected
    given = {"target_entropy": -1.5, "replay_buffer_class": "HerReplayBuffer"}
    assert _off_policy_entries(SAC, given, box) == {"target_entropy": -1.5}


def _check_zoo_agent(folder: Path, env_id: str, shape: str | None, episode: bool = True) -> None:
    """rds-gym loads the zoo's run safely and acts as the zoo's own (trusting) load does."""
    import pickle

    from rds_gym.agents.loading import load_agent

    agent = load_agent(folder, env_id=env_id, shape=shape)
    name = folder.name.rsplit("_", 1)[0]
    algo = folder.parent.name  # logs/<algo>/<env>_<n>
    if algo == "tqc":
        from sb3_contrib import TQC  # type: ignore[import-not-found]

        cls: type = TQC
    else:
        from stable_baselines3 import SAC

        cls = {"ppo": PPO, "sac": SAC}[algo]
    model = cls.load(folder / f"{name}.zip", device="cpu")  # the oracle: SB3 unpickling the zoo's files
    with open(folder / name / "vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    rng = np.random.default_rng(0)
    n_obs = agent.n_obs
    obs = rng.normal(size=(16, n_obs)) * 10.0
    obs[:, -1] = rng.uniform(0, 1, 16)
    expected, _ = model.predict(vn.normalize_obs(obs), deterministic=True)
    if getattr(agent.residual, "stateful", False):  # an RDS residual: its base's clock starts with the state
        expected, _ = agent.residual.compose(obs, expected)
    elif agent.residual is not None:
        expected = agent.residual(obs, expected)
    np.testing.assert_allclose(agent.predict(obs)[0], expected, atol=1e-6)
    if not episode:
        return
    env = plain_env(env_id, shape, agent.observation_kwargs)
    try:
        from rds_gym.agents.episodes import run_episode

        rec = run_episode(env, agent, 0, 0)
        assert rec["steps"] > 0 and np.isfinite(rec["sea"])
    finally:
        env.close()


def test_zoo_trains_from_ppo_yml_and_rds_gym_evaluates_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from rds_gym import cli

    folder = _zoo_train(tmp_path, CONFIG_DIR / "ppo.yml", LASA, ["shape:'Angle'"], in_process=True)
    _check_zoo_agent(folder, LASA, "Angle", episode=False)
    assert cli.main(["evaluate", "--agent", str(folder), "--episodes", "1"]) == 0
    assert "Angle" in capsys.readouterr().out


ZOO_RUNS = [
    *[
        (file, "ppo", env_id)
        for file in ("ppo.yml", "bc_ppo.yml", "residual_ppo.yml", "rds_residual_ppo.yml")
        for env_id in (LASA, JOINT)
    ],
    ("sac.yml", "sac", LASA),
    ("sac_demo.yml", "sac", LASA),
    ("residual_sac.yml", "sac", LASA),
    ("rds_residual_sac.yml", "sac", LASA),
    ("tqc.yml", "tqc", LASA),
    ("bc.yml", "ppo", LASA),
]
"""(config file, the zoo's algorithm, environment) of :func:`test_zoo_trains_from_every_config_file`."""


def test_the_zoo_test_covers_every_config_file_a_user_trains_from() -> None:
    from rds_gym.agents.ds_settings import SETTINGS_FILE
    from rds_gym.agents.variant import get_variant

    # every file but the DS methods' bench settings (nothing trains from it)
    files = {p.name for p in CONFIG_DIR.glob("*.yml")} - {SETTINGS_FILE.name}
    assert {file for file, _, _ in ZOO_RUNS} == files
    assert {get_variant(n).config_file for n in variant_names()} == files


@pytest.mark.slow
@pytest.mark.parametrize(
    ("file", "algo", "env_id"), [pytest.param(*run, id="-".join(run)) for run in ZOO_RUNS]
)
def test_zoo_trains_from_every_config_file(tmp_path: Path, file: str, algo: str, env_id: str) -> None:
    """rl-baselines3-zoo trains from every config file in the package, as it is (256 steps), and
    rds-gym loads and runs what it wrote. The zoo trains its own plain algorithm from a file's entries:
    PPO from the PPO files and bc.yml, SAC from sac.yml, sac_demo.yml and residual_sac.yml (rds-gym's
    own sections sit in top-level ``rds_gym_<section>`` tables the zoo never reads; the residual is an
    ``env_wrapper`` the zoo applies), TQC from tqc.yml."""
    if algo == "tqc":
        pytest.importorskip("sb3_contrib")
    shape = "Sshape" if env_id == LASA else None
    folder = _zoo_train(tmp_path, CONFIG_DIR / file, env_id, [f"shape:'{shape}'"] if shape else [], algo=algo)
    _check_zoo_agent(folder, env_id, shape)


def test_cli_records_an_episode_of_a_saved_agent(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from PIL import Image

    from rds_gym import cli

    gif = tmp_path / "run.gif"
    argv = ["record", "--agent", str(tiny), "--out", str(gif), "--every", "100", "--size", "64"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    with Image.open(gif) as im:
        # the 64 x 64 frame and, below it, its colour key (a strip as wide as the frame)
        assert im.size[0] == 64 and im.size[1] > 64 and im.n_frames >= 2
    assert "from start 0" in out and str(gif) in out
    assert cli.main(["record", "--agent", str(tiny), "--out", str(tmp_path / "x.txt")]) == 2
    assert ".gif" in capsys.readouterr().err


def test_action_distribution_and_the_saturation_diagnostic(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An analytic case: a policy whose Gaussian mean is set to 3 (beyond the bound 1) reports that mean
    and its deviation, and acts at the bound at every step; with the mean set to 0 it never does."""
    import torch

    from rds_gym.agents import load_agent
    from rds_gym.bench import diagnose

    agent = load_agent(tiny)
    policy = agent.model.policy
    obs = np.zeros((5, agent.n_obs))
    for mean, at_bound in ((3.0, 1.0), (0.0, 0.0)):
        with torch.no_grad():
            policy.action_net.weight.zero_()
            policy.action_net.bias.fill_(mean)
            policy.log_std.fill_(float(np.log(0.2)))
        m, s = agent.action_distribution(obs)
        assert m.shape == s.shape == (5, 2)
        assert np.allclose(m, mean, atol=1e-6) and np.allclose(s, 0.2, atol=1e-6)
        (ep,) = diagnose.saturation(agent, demos=(0,))
        assert ep["at_bound"] == at_bound and not ep["success"]
        assert np.allclose(ep["mean_abs"], mean, atol=1e-6) and np.allclose(ep["std"], 0.2, atol=1e-6)
    with pytest.raises(ValueError, match="observation must have shape"):
        agent.action_distribution(np.zeros(agent.n_obs + 1))
    monkeypatch.setattr(policy, "_squash_output", True)  # as an off-policy (SAC) policy is
    with pytest.raises(TypeError, match="squashed"):
        agent.action_distribution(obs[0])
    # the command: one row per run directory, written with the command that made it
    out = tmp_path / "diag.md"
    assert diagnose.main([str(tiny), "--out", str(out)]) == 0
    text = out.read_text()
    assert text.startswith(f"Written by `python -m rds_gym.bench.diagnose {tiny}`")
    assert f"| {tiny.name} | 3 |" in text
