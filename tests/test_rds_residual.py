"""Residual RL on RDS itself (rds-residual-ppo, rds-residual-sac): zero at initialisation, bounded
authority, the fitted base saved with the agent, the skill track's information rule.

The independent truth for step 0 is the bench's own Linear+RDS row: its DS agent is fitted by the
bench's job code (:func:`rds_gym.bench.runner._train_ds`) and evaluated by the bench's evaluation
(:func:`rds_gym.bench.evaluate.evaluate_agent`) under the skill track, and a freshly built residual
agent must score within 1 % of it on each shape.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import rds_gym  # noqa: F401
from rds_gym.agents.rds_residual import initial_agent
from rds_gym.agents.variant import get_variant
from rds_gym.agents.wrappers import AUTHORITY, RDSResidualAction, RDSResidualMap
from rds_gym.bench.evaluate import env_kwargs, evaluate_agent
from rds_gym.bench.protocol import SKILL_PROTOCOL, SKILL_TEST_SHAPES, InformationError, check_information
from rds_gym.bench.runner import Job, _train_ds
from rds_gym.envs import observed_information, task_spec
from rds_gym.protocol import TRAIN_DEMOS

LASA = "rds_gym/LasaDraw-v0"
VARIANTS = ("rds-residual-ppo", "rds-residual-sac")
DEFAULT_SHAPES = ("Angle", "Sshape")
CLEAN_SKILL = replace(SKILL_PROTOCOL, name="skill-clean-test", offset_shapes=(), perturbation_shapes=())
"""The skill track (its information check) on the 7 clean starts only: the default run's budget."""
ONE_DRAW_SKILL = replace(SKILL_PROTOCOL, name="skill-one-draw-test", draws=1, perturbation_shapes=())
"""The skill track's offsets with one draw each, clean starts too (the slow test)."""

_BASES: dict[str, object] = {}


def linear_rds_row(shape: str):
    """The bench's Linear+RDS DS agent for ``shape`` (its job code), fitted once per test session."""
    if shape not in _BASES:
        agent, _ = _train_ds(Job("Linear+RDS", LASA, shape, protocol=SKILL_PROTOCOL.name), Path("."))
        _BASES[shape] = agent
    return _BASES[shape]


def _mean_sea(records) -> float:
    return float(np.mean([r["sea"] for r in records]))


def _step0_against_row(shape: str, protocol) -> None:
    row = linear_rds_row(shape)
    expected = evaluate_agent(row, LASA, shape, protocol=protocol)
    for variant in VARIANTS:
        agent = initial_agent(variant, LASA, shape, base=row)
        got = evaluate_agent(agent, LASA, shape, protocol=protocol)
        assert len(got) == len(expected) > 0
        assert _mean_sea(got) == pytest.approx(_mean_sea(expected), rel=0.01), (variant, shape)
        for g, e in zip(got, expected, strict=True):  # per episode, too: the same rollout
            assert g["sea"] == pytest.approx(e["sea"], rel=0.01), (variant, shape, g["demo"])
            assert g["success"] == e["success"]
        assert "scored reference" not in got[0]["observes"], got[0]["observes"]


@pytest.mark.parametrize("shape", DEFAULT_SHAPES)
def test_step0_sea_is_the_linear_rds_rows(shape: str) -> None:
    _step0_against_row(shape, CLEAN_SKILL)


@pytest.mark.slow
@pytest.mark.parametrize("shape", SKILL_TEST_SHAPES)
def test_step0_sea_is_the_linear_rds_rows_on_every_skill_shape(shape: str) -> None:
    _step0_against_row(shape, ONE_DRAW_SKILL)


def test_zero_mean_at_construction_and_exploration_kept() -> None:
    row = linear_rds_row("Sshape")
    ppo = initial_agent("rds-residual-ppo", LASA, "Sshape", base=row)
    net = ppo.model.policy.action_net
    assert not net.weight.abs().sum() and not net.bias.abs().sum()
    assert float(ppo.model.policy.log_std.detach().exp().min()) > 0.5  # ppo.yml's exploration noise
    obs = np.random.default_rng(0).normal(size=(16, ppo.n_obs)).astype(np.float32)
    mean, std = ppo.action_distribution(obs)
    assert np.array_equal(mean, np.zeros_like(mean)) and (std > 0.5).all()
    sac = initial_agent("rds-residual-sac", LASA, "Sshape", base=row)
    actor = sac.model.policy.actor
    assert not actor.mu.weight.abs().sum() and not actor.mu.bias.abs().sum()
    assert actor.latent_pi[0].weight.abs().sum() > 0  # the rest keeps SB3's initialisation
    with torch.no_grad():
        sampled = actor(torch.as_tensor(obs), deterministic=False).numpy()
    assert sampled.std() > 0.1  # stochastic actions explore


def test_the_correction_is_bounded_by_the_authority() -> None:
    row = linear_rds_row("Sshape")
    m = RDSResidualMap(row, AUTHORITY)
    rng = np.random.default_rng(1)
    spec = row.spec
    for _ in range(20):
        n = int(rng.integers(1, 6))
        obs = np.zeros((n, 2 * spec.dim + 1 + 4 * spec.dim))
        obs[:, spec.position_slice] = spec.goal + rng.uniform(-300, 300, size=(n, spec.dim))
        state = rng.uniform(0, 20, size=(n, 1))  # anywhere on the base's clock, the switch-off included
        residual = rng.uniform(-3, 3, size=(n, spec.dim))  # beyond the action box as well
        base, _ = m.base_action(obs, state)
        command, new_state = m.compose(obs, residual, state)
        assert np.all(np.abs(command - base) <= AUTHORITY + 1e-6)
        assert np.all(np.abs(command) <= 1.0)
        unclipped = base + AUTHORITY * np.clip(residual, -1, 1)
        assert np.allclose(command, np.clip(unclipped, -1, 1), atol=1e-6)
        assert np.allclose(new_state, state + spec.control_dt)
        full, _ = m.compose(obs, np.sign(residual), state)  # full authority is reached, where unclipped
        inside = np.abs(base + AUTHORITY * np.sign(residual)) < 1
        assert np.allclose(np.abs(full - base)[inside], AUTHORITY, atol=1e-6)
    with pytest.raises(ValueError, match="authority"):
        RDSResidualMap(row, 0.0)
    with pytest.raises(ValueError, match="authority"):
        RDSResidualMap(row, 1.5)
    with pytest.raises(TypeError, match="fitted DSAgent"):
        RDSResidualMap(object(), AUTHORITY)


def test_the_training_wrapper_with_zero_correction_is_the_ds_agent() -> None:
    row = linear_rds_row("Sshape")
    kwargs = {"shape": "Sshape", "demos": list(TRAIN_DEMOS), "reference_offsets": [0, 5, 10, 20]}
    wrapped = RDSResidualAction(gym.make(LASA, **kwargs), base=row)
    plain = gym.make(LASA, **env_kwargs(row, "Sshape"))
    try:
        obs_w, _ = wrapped.reset(seed=5, options={"demo": 1})
        obs_p, _ = plain.reset(seed=5, options={"demo": 1})
        state = None
        for k in range(400):
            action, state = row.predict(obs_p, state, np.array([k == 0]))
            obs_p, _, term_p, trunc_p, _ = plain.step(action)
            obs_w, _, term_w, trunc_w, _ = wrapped.step(np.zeros(2, dtype=np.float32))
            assert np.array_equal(obs_w[:5], obs_p), k
            assert (term_w, trunc_w) == (term_p, trunc_p)
            if term_p or trunc_p:
                break
    finally:
        wrapped.close()
        plain.close()
    with pytest.raises(ValueError, match="asked for"):
        RDSResidualAction(gym.make(LASA, shape="Sshape"), method="SEDS+RDS", base=row)
    with pytest.raises(ValueError, match="built for"):
        RDSResidualAction(gym.make(LASA, shape="Angle"), base=row)


def test_save_load_round_trip_acts_identically(tmp_path: Path) -> None:
    from rds_gym.agents.learned import LearnedAgent
    from rds_gym.agents.loading import load_agent

    row = linear_rds_row("Sshape")
    for variant in VARIANTS:
        agent = initial_agent(variant, LASA, "Sshape", base=row, seed=3)
        policy = agent.model.policy
        layer = policy.action_net if variant.endswith("ppo") else policy.actor.mu
        with torch.no_grad():  # a non-zero correction, so the round trip has something to keep
            layer.weight.normal_(0.0, 0.5)
            layer.bias.normal_(0.0, 0.5)
        out = agent.save(tmp_path / variant)
        assert (out / RDSResidualMap.FILE).is_file()
        loaded = load_agent(out, env_id=LASA, shape="Sshape")
        assert isinstance(loaded, LearnedAgent) and isinstance(loaded.residual, RDSResidualMap)
        assert loaded.residual.authority == AUTHORITY and loaded.residual.method == "Linear+RDS"
        env = gym.make(LASA, **env_kwargs(loaded, "Sshape"))
        try:
            obs, _ = env.reset(seed=0, options={"demo": 4})
            s_a = s_b = None
            moved = False
            for k in range(150):
                start, before = np.array([k == 0]), s_a
                a, s_a = agent.predict(obs[None], s_a, start)
                b, s_b = loaded.predict(obs[None], s_b, start)
                assert np.array_equal(a, b) and np.array_equal(s_a, s_b), (variant, k)
                base, _ = loaded.residual.base_action(obs[None], before, start)
                moved |= not np.allclose(a, base)
                obs, _, terminated, truncated, _ = env.step(a[0])
                if terminated or truncated:
                    break
            assert moved  # the correction did act
        finally:
            env.close()
        with pytest.raises(ValueError, match="state must be None"):
            LearnedAgent(loaded.model, loaded.normalizer, loaded.meta).predict(obs, np.zeros((1, 1)))


def test_information_is_declared_and_the_skill_track_accepts_it() -> None:
    row = linear_rds_row("Sshape")
    for variant in VARIANTS:
        agent = initial_agent(variant, LASA, "Sshape", base=row)
        assert observed_information(agent.observation_kwargs, TRAIN_DEMOS)[-1] == "training reference"
        assert check_information(agent, "skill", TRAIN_DEMOS)[-1] == "training reference"
        sees_held_out = {"demos": [0, 1, 2, 4], "start_noise": 0.0, "reference_offsets": [0, 5]}
        leaking = initial_agent(variant, LASA, "Sshape", base=row, config={"env_kwargs": sees_held_out})
        with pytest.raises(InformationError, match="scored demonstration"):
            check_information(leaking, "skill", TRAIN_DEMOS)


def test_configs_inherit_their_base_learners_settings() -> None:
    from rds_gym.agents.config import CONFIG_DIR

    for variant, base in (("rds-residual-ppo", "ppo"), ("rds-residual-sac", "sac")):
        v, b = get_variant(variant), get_variant(base)
        for env_id in (LASA, "rds_gym/JointReshape-v0"):
            mine, theirs = v.load_config(env_id), b.load_config(env_id)
            wrappers = mine.pop("env_wrapper")
            assert wrappers[-1] == {"rds_gym.agents.wrappers.RDSResidualAction": {
                "method": "Linear+RDS", "authority": AUTHORITY}}  # fmt: skip
            assert wrappers[:-1] == (theirs.pop("env_wrapper", None) or [])
            theirs.pop("n_timesteps"), mine.pop("n_timesteps")
            assert mine == theirs, (variant, env_id)
    raw = yaml.safe_load((CONFIG_DIR / "rds_residual_sac.yml").read_text())
    assert "default" in raw


def test_the_old_residual_names_keep_their_base() -> None:
    from rds_gym.agents.wrappers import ResidualDSAction

    for old in ("residual-ppo", "residual-sac"):
        v = get_variant(old)
        plan = v.plan(v.load_config(LASA))
        assert [cls for cls, _ in plan.wrappers if cls in (ResidualDSAction, RDSResidualAction)] == [
            ResidualDSAction
        ]
    v = get_variant("rds-residual-sac")
    with pytest.raises(ValueError, match="exactly one rds_gym.agents.wrappers.RDSResidualAction"):
        v.plan({**v.load_config(LASA), "env_wrapper": []})
    with pytest.raises(ValueError, match="must not use ResidualDSAction"):
        v.plan({**v.load_config(LASA), "env_wrapper": [
            {"rds_gym.agents.wrappers.ResidualDSAction": {}},
            {"rds_gym.agents.wrappers.RDSResidualAction": {}},
        ]})  # fmt: skip
    with pytest.raises(ValueError, match="must not use RDSResidualAction"):
        get_variant("sac").plan(
            {
                **get_variant("sac").load_config(LASA),
                "env_wrapper": ["rds_gym.agents.wrappers.RDSResidualAction"],
            }
        )
    with pytest.raises(ValueError, match="RDS residual agents"):
        initial_agent("sac", LASA, "Sshape")


def test_spec_of_the_row_matches_the_training_envs() -> None:
    row = linear_rds_row("Sshape")
    env = gym.make(LASA, shape="Sshape", demos=[0, 1, 2], reference_offsets=[0, 5, 10, 20])
    try:
        spec = task_spec(env)
    finally:
        env.close()
    assert spec.position_slice == row.spec.position_slice and spec.max_speed == row.spec.max_speed


def test_the_skill_grid_runs_them_and_keeps_its_committed_records() -> None:
    from rds_gym import bench

    jobs = bench.grid_jobs(bench.SKILL)
    ids = {j.job_id for j in jobs}
    for variant in VARIANTS:
        mine = [j for j in jobs if j.agent == variant]
        assert {j.shape for j in mine} == set(SKILL_TEST_SHAPES) and {j.kind for j in mine} == {"learned"}
        assert len(mine) == len(SKILL_TEST_SHAPES) * len(bench.SKILL.learned_seeds)
    assert {j.timesteps for j in jobs if j.agent == "rds-residual-ppo"} == {bench.SKILL.budget("ppo")}
    assert {j.timesteps for j in jobs if j.agent == "rds-residual-sac"} == {bench.SKILL.budget("sac")}
    runs = Path(__file__).resolve().parents[1] / "results" / "skill" / "runs"
    stored = {p.stem for p in runs.glob("*.json")}
    assert stored and stored <= ids  # every committed skill record is still one of the grid's jobs
