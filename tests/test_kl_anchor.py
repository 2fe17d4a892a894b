"""PPO with a KL anchor (rds_gym.agents.kl_anchor): SB3's PPO as the oracle, the KL in closed form."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from rds_gym.agents.kl_anchor import AnchoredPPO, gaussian_kl

SMALL = {"n_steps": 64, "batch_size": 32, "n_epochs": 3, "policy_kwargs": {"net_arch": [16, 16]}}


def _make(cls: type, **kwargs: object) -> PPO:
    return cls("MlpPolicy", gym.make("Pendulum-v1"), seed=3, device="cpu", **{**SMALL, **kwargs})  # type: ignore[no-any-return]


def _flat(model: PPO) -> np.ndarray:
    return torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy()


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"clip_range_vf": 0.2, "ent_coef": 0.01}, {"target_kl": 1e-4}],
    ids=["plain", "vf-clip", "kl-stop"],
)
def test_without_an_anchor_the_update_is_sb3_ppos(kwargs: dict) -> None:
    torch.set_num_threads(1)
    start = _flat(_make(PPO, **kwargs))
    # built and trained one after the other: each starts from the same seeded global RNG state
    plain = _make(PPO, **kwargs).learn(192)
    anchored = _make(AnchoredPPO, **kwargs).learn(192)
    assert not np.array_equal(_flat(plain), start)  # it learned
    np.testing.assert_allclose(_flat(anchored), _flat(plain), rtol=0, atol=1e-6)
    assert anchored._n_updates == plain._n_updates  # the KL early stop fired at the same minibatch


def test_gaussian_kl_matches_the_closed_form() -> None:
    a, b = _make(AnchoredPPO), _make(AnchoredPPO)
    with torch.no_grad():
        b.policy.log_std.add_(0.4)
        for p in b.policy.action_net.parameters():
            p.add_(0.3)
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(50, 3)), dtype=torch.float32)
    kl = float(gaussian_kl(a.policy, b.policy, obs).detach())
    with torch.no_grad():
        d1, d2 = a.policy.get_distribution(obs).distribution, b.policy.get_distribution(obs).distribution
        m1, s1, m2, s2 = d1.mean.numpy(), d1.stddev.numpy(), d2.mean.numpy(), d2.stddev.numpy()
    closed = np.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5
    assert kl == pytest.approx(float(closed.sum(axis=1).mean()), rel=1e-5)
    assert float(gaussian_kl(a.policy, a.policy, obs).detach()) == pytest.approx(0.0, abs=1e-7)


def test_the_anchor_holds_the_policy_near_its_reference() -> None:
    # The same rollout buffer, updated 10 times with and without the anchor: RL training itself is
    # chaotic (last-bit differences grow), a fixed buffer keeps the comparison to the anchor alone.
    torch.set_num_threads(1)
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(200, 3)), dtype=torch.float32)
    drift = {}
    for beta in (0.0, 100.0):
        model = _make(AnchoredPPO, learning_rate=3e-3).learn(64)  # one rollout in the buffer
        model.set_anchor(beta)
        for _ in range(10):
            model.train()
        drift[beta] = float(gaussian_kl(model.policy, model.anchor, obs).detach())
    assert drift[0.0] > 1e-3  # free, the policy moves away from where it started (measured 0.0061)
    assert drift[100.0] < 0.05 * drift[0.0]  # measured 1.2e-5


def test_anchor_weight_is_checked_and_not_saved(tmp_path) -> None:
    model = _make(AnchoredPPO)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="anchor beta"):
            model.set_anchor(bad)
    model.policy.get_distribution(torch.zeros(4, 3)).distribution.mean.sum().backward()  # a cached graph
    model.set_anchor(2.0)
    obs = torch.zeros(4, 3)
    assert float(gaussian_kl(model.policy, model.anchor, obs).detach()) == 0.0  # a copy of the policy
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")  # a plain PPO policy
    assert not hasattr(loaded, "anchor_beta") or loaded.anchor_beta == 0.0
    np.testing.assert_array_equal(_flat(loaded), _flat(model))
