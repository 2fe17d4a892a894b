"""PPO with a KL anchor: the clipped surrogate plus ``beta · KL(pi_theta || pi_ref)`` to a frozen policy.

The ``bc-ppo-kl`` variant (:mod:`rds_gym.agents.bc_ppo`) fine-tunes a cloned policy with it:
``pi_ref`` is the policy right after behaviour cloning, so the fine-tune maximises the KL-regularised
objective ``E[return] - beta · E_s[KL(pi_theta(.|s) || pi_ref(.|s))]`` over the states of its own
rollouts (KL-regularised RL towards a behaviour prior, as in VPT's fine-tune, Baker et al. 2022).
PPO's own ``target_kl`` and clip bound one update's step from the *previous* policy; they do not
stop the policy drifting away from the clone over many updates, which the anchor does.

:meth:`AnchoredPPO.train` is PPO's update (Schulman et al. 2017: clipped surrogate on normalised
advantages, value regression, entropy bonus, the approximate-KL early stop, gradient clipping), with
the anchor term added to each minibatch's loss; without an anchor it is plain PPO's update.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.utils import explained_variance

from rds_gym import validation

__all__ = ["AnchoredPPO", "gaussian_kl"]


def gaussian_kl(policy: Any, reference: Any, observations: torch.Tensor) -> torch.Tensor:
    """Mean over ``observations`` of ``KL(policy(.|s) || reference(.|s))``, summed over action dims.

    Both are SB3 actor-critic policies with diagonal Gaussian actions; gradients flow into ``policy``
    only.
    """
    dist = policy.get_distribution(observations).distribution
    with torch.no_grad():
        ref = reference.get_distribution(observations).distribution
    return torch.distributions.kl_divergence(dist, ref).sum(dim=-1).mean()


class AnchoredPPO(PPO):
    """SB3 PPO whose update adds ``anchor_beta · KL(pi || anchor)`` (see the module docstring).

    :meth:`set_anchor` freezes a copy of the current policy as the anchor. Neither the anchor nor its
    weight is saved with the model: a saved agent is a plain PPO policy (and loads as one).
    """

    anchor: Any = None
    anchor_beta: float = 0.0

    def set_anchor(self, beta: float) -> None:
        """Freeze a copy of the current policy as ``pi_ref`` and weight the KL to it by ``beta``."""
        beta = validation.non_negative("anchor beta", beta)
        # A fresh policy with the current weights (a deepcopy would also copy the last forward pass's
        # cached distribution, whose tensors are not graph leaves after behaviour cloning).
        self.anchor = self.policy_class(  # type: ignore[operator]
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        )
        self.anchor.load_state_dict(self.policy.state_dict())
        self.anchor.set_training_mode(False)
        for p in self.anchor.parameters():
            p.requires_grad_(False)
        self.anchor_beta = beta

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "anchor", "anchor_beta"]

    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_vf = None
        if self.clip_range_vf is not None:
            clip_vf = self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        names = {"pg": "policy_gradient_loss", "value": "value_loss", "entropy": "entropy_loss",
                 "anchor_kl": "anchor_kl", "clip_fraction": "clip_fraction"}  # fmt: skip
        logs: dict[str, list[float]] = {k: [] for k in names}
        approx_kls: list[float] = []
        stop = False
        for _ in range(self.n_epochs):
            approx_kls = []
            for batch in self.rollout_buffer.get(self.batch_size):
                values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, batch.actions)
                adv = batch.advantages
                if self.normalize_advantage and len(adv) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                log_ratio = log_prob - batch.old_log_prob
                ratio = torch.exp(log_ratio)
                pg_loss = -torch.min(adv * ratio, adv * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
                values = values.flatten()
                if clip_vf is not None:
                    values = batch.old_values + torch.clamp(values - batch.old_values, -clip_vf, clip_vf)
                value_loss = torch.nn.functional.mse_loss(batch.returns, values)
                entropy_loss = -torch.mean(-log_prob if entropy is None else entropy)
                loss = pg_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                if self.anchor is not None and self.anchor_beta > 0:
                    anchor_kl = gaussian_kl(self.policy, self.anchor, batch.observations)
                    loss = loss + self.anchor_beta * anchor_kl
                    logs["anchor_kl"].append(float(anchor_kl.detach()))
                with torch.no_grad():  # the k3 estimator of KL(old || new), as SB3's early stop
                    approx_kl = float(torch.mean(torch.exp(log_ratio) - 1 - log_ratio))
                approx_kls.append(approx_kl)
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    stop = True
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                logs["pg"].append(float(pg_loss.detach()))
                logs["value"].append(float(value_loss.detach()))
                logs["entropy"].append(float(entropy_loss.detach()))
                logs["clip_fraction"].append(float(torch.mean((torch.abs(ratio - 1) > clip).float())))
            self._n_updates += 1
            if stop:
                break
        self.logger.record(
            "train/explained_variance",
            explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()),
        )
        for key, name in names.items():
            if logs[key]:
                self.logger.record(f"train/{name}", float(np.mean(logs[key])))
        if approx_kls:
            self.logger.record("train/approx_kl", float(np.mean(approx_kls)))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip)
