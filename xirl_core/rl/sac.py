"""Soft actor-critic with a learned temperature (Haarnoja et al. 2018; the XIRL setting).

One ``update`` per call: the critics every call; the actor and the temperature every
``actor_update_every`` calls; the target critics (Polyak, ``tau``) every
``critic_target_update_every`` calls (reference: 1 and 2).

Bootstrapping (a defect of the reference we correct; docs/design/rl.md): the critic
target is cut only by a real termination. A time-limit truncation is no end of the task,
so its transition is stored with ``terminated = 0`` and bootstraps from Q(s_{t+1}) like
any other.

Speed without changing the algorithm (benchmarks/rl_throughput.py): with
``precision="bf16"`` the networks' forward passes in ``update`` (critic, target critic,
actor) run under bf16 autocast, which on a CPU with AMX units makes the paper's
2 x 1024 networks several times faster; parameters, Adam states, the critic target,
the losses, log-probabilities and the temperature stay fp32 (``networks`` casts every
output back). ``act`` stays fp32: on a few observations it is as fast and exact. The
Adam optimisers are the fused (single-kernel) ones, and the actor and temperature
losses share one backward pass (their gradients do not mix: each uses the other's
value detached).
"""

from __future__ import annotations

import copy
import math
from contextlib import AbstractContextManager
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from xirl_core.models.precision import resolve_precision
from xirl_core.rl.buffer import Batch
from xirl_core.rl.networks import DoubleCritic, SquashedGaussianActor


def critic_target(
    rewards: torch.Tensor,
    terminated: torch.Tensor,
    next_q: torch.Tensor,
    next_log_prob: torch.Tensor,
    alpha: torch.Tensor | float,
    discount: float,
) -> torch.Tensor:
    """r + gamma * (1 - terminated) * (min target Q(s', a') - alpha * log pi(a' | s'))."""
    soft_value = next_q - alpha * next_log_prob
    return rewards + discount * (1.0 - terminated) * soft_value


class SAC:
    """Actor, two critics and their targets, log-temperature, and their Adam optimisers.

    ``precision``: ``fp32``, ``bf16`` or ``auto`` (bf16 on a CPU with bf16 matrix units,
    fp32 elsewhere: ``models.precision.resolve_precision``); the resolved value is
    ``self.precision``.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        *,
        hidden_sizes: list[int],
        lr: float = 3e-4,
        betas: tuple[float, float] = (0.9, 0.999),
        init_temperature: float = 0.1,
        learn_temperature: bool = True,
        target_entropy: float | None = None,
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
        discount: float = 0.99,
        tau: float = 0.005,
        critic_target_update_every: int = 2,
        actor_update_every: int = 1,
        device: str | torch.device = "cpu",
        precision: str = "fp32",
    ) -> None:
        self.device = torch.device(device)
        self.precision = resolve_precision(precision, self.device)
        self.action_dim = int(action_dim)
        self.discount = float(discount)
        self.tau = float(tau)
        self.critic_target_update_every = int(critic_target_update_every)
        self.actor_update_every = int(actor_update_every)
        self.learn_temperature = bool(learn_temperature)
        # -|A|: the usual heuristic target (docs/design/rl.md).
        self.target_entropy = -float(action_dim) if target_entropy is None else target_entropy
        self.actor = SquashedGaussianActor(
            obs_dim, action_dim, list(hidden_sizes), log_std_min, log_std_max
        ).to(self.device)
        self.critic = DoubleCritic(obs_dim, action_dim, list(hidden_sizes)).to(self.device)
        self.critic_target = copy.deepcopy(self.critic)
        self.critic_target.requires_grad_(False)
        self.log_alpha = torch.tensor(
            math.log(init_temperature), dtype=torch.float32, device=self.device, requires_grad=True
        )
        # Fused Adam: one kernel per step instead of ~10 per parameter (5x faster on
        # the paper's networks on a CPU); the same update rule.
        self._fused = self.device.type in ("cpu", "cuda")
        adam: dict[str, Any] = {"lr": lr, "betas": betas, "fused": self._fused or None}
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), **adam)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), **adam)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], **adam)
        self.updates = 0

    def _autocast(self) -> AbstractContextManager:
        """bf16 autocast of the networks' forward passes, or nothing (fp32)."""
        return torch.autocast(
            self.device.type, dtype=torch.bfloat16, enabled=self.precision == "bf16"
        )

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.exp()

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Actions [N, A] in (-1, 1) for observations [N, D]: sampled, or tanh(mu)."""
        x = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        if deterministic:
            action = self.actor.deterministic(x)
        else:
            action, _ = self.actor.sample(x)
        return action.cpu().numpy()

    def _tensors(self, batch: Batch) -> tuple[torch.Tensor, ...]:
        return tuple(
            torch.from_numpy(np.ascontiguousarray(a)).to(self.device, non_blocking=True)
            for a in (batch.obs, batch.actions, batch.rewards, batch.next_obs, batch.terminated)
        )

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One SAC update on ``batch``; returns its ``train/...`` metrics as detached 0-d
        tensors (turning them into floats here would wait for the GPU every update)."""
        obs, actions, rewards, next_obs, terminated = self._tensors(batch)
        alpha = self.alpha.detach()
        metrics = self._update_critic(obs, actions, rewards, next_obs, terminated, alpha)
        self.updates += 1
        if self.updates % self.actor_update_every == 0:
            metrics.update(self._update_actor_and_alpha(obs))
        if self.updates % self.critic_target_update_every == 0:
            self._soft_update_target()
        metrics["train/alpha"] = self.alpha.detach()
        return metrics

    def _update_critic(
        self, obs, actions, rewards, next_obs, terminated, alpha
    ) -> dict[str, torch.Tensor]:
        with torch.no_grad():
            with self._autocast():  # the networks' outputs come back fp32
                next_actions, next_log_prob = self.actor.sample(next_obs)
                tq1, tq2 = self.critic_target(next_obs, next_actions)
            target = critic_target(
                rewards, terminated, torch.min(tq1, tq2), next_log_prob, alpha, self.discount
            )
        with self._autocast():
            q1, q2 = self.critic(obs, actions)
        loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.critic_opt.step()
        return {"train/critic_loss": loss.detach(), "train/q": q1.detach().mean()}

    def _update_actor_and_alpha(self, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        # The critics are constants here: no gradient is computed for them.
        self.critic.requires_grad_(False)
        try:
            with self._autocast():
                actions, log_prob = self.actor.sample(obs)
                q1, q2 = self.critic(obs, actions)
        finally:
            self.critic.requires_grad_(True)
        actor_loss = (self.alpha.detach() * log_prob - torch.min(q1, q2)).mean()
        metrics = {
            "train/actor_loss": actor_loss.detach(),
            "train/entropy": -log_prob.detach().mean(),
        }
        self.actor_opt.zero_grad(set_to_none=True)
        loss = actor_loss
        if self.learn_temperature:
            # Its own gradient only reaches log_alpha (log_prob is detached), and the
            # actor loss's only the actor (alpha is detached): one backward for both.
            alpha_loss = (self.alpha * (-log_prob.detach() - self.target_entropy)).mean()
            self.alpha_opt.zero_grad(set_to_none=True)
            loss = actor_loss + alpha_loss
            metrics["train/alpha_loss"] = alpha_loss.detach()
        loss.backward()
        self.actor_opt.step()
        if self.learn_temperature:
            self.alpha_opt.step()
        return metrics

    @torch.no_grad()
    def _soft_update_target(self) -> None:
        online = list(self.critic.parameters())
        target = list(self.critic_target.parameters())
        torch._foreach_lerp_(target, online, self.tau)

    # -- checkpoints ------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Tensors and plain values only (loads with ``torch.load(weights_only=True)``)."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "alpha_opt": self.alpha_opt.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"].to(self.device))
        for name in ("actor_opt", "critic_opt", "alpha_opt"):
            opt = getattr(self, name)
            opt.load_state_dict(state[name])
            # A saved param group carries the saving run's implementation flags
            # (checkpoint format 1 was written by the unfused Adam): keep this run's.
            for group in opt.param_groups:
                group["fused"], group["foreach"] = self._fused or None, None
        self.updates = int(state["updates"])
