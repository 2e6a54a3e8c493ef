"""SAC's networks: ReLU MLPs with orthogonal weights and zero biases (spec xirl.md, "SAC").

- ``SquashedGaussianActor``: obs -> a diagonal Gaussian over pre-tanh actions, its
  log-std squashed smoothly into [log_std_min, log_std_max]; actions are tanh of a
  sample, so they lie in (-1, 1), the env's action box.
- ``DoubleCritic``: two independent Q(obs, action) MLPs (clipped double Q).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

LOG_2 = math.log(2.0)
LOG_2PI = math.log(2.0 * math.pi)


def orthogonal_init(module: nn.Module) -> None:
    """Orthogonal weights (gain 1) and zero biases for every Linear, as the reference."""
    if isinstance(module, nn.Linear):
        nn.init.orthogonal_(module.weight)
        if module.bias is not None:
            nn.init.zeros_(module.bias)


def mlp(in_dim: int, hidden_sizes: list[int], out_dim: int) -> nn.Sequential:
    """Linear-ReLU layers of ``hidden_sizes`` then a linear output, initialised."""
    layers: list[nn.Module] = []
    width = in_dim
    for hidden in hidden_sizes:
        layers += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    layers.append(nn.Linear(width, out_dim))
    net = nn.Sequential(*layers)
    net.apply(orthogonal_init)
    return net


def tanh_log_det(pre_tanh: torch.Tensor) -> torch.Tensor:
    """log |d tanh(u) / du| = log(1 - tanh(u)^2), summed over the last axis, written as
    2 (log 2 - u - softplus(-2u)) so it stays finite where tanh(u) rounds to +-1."""
    return (2.0 * (LOG_2 - pre_tanh - F.softplus(-2.0 * pre_tanh))).sum(-1)


class SquashedGaussianActor(nn.Module):
    """pi(a | s) = tanh(N(mu(s), sigma(s)^2)), diagonal."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden_sizes: list[int],
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
    ) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden_sizes, 2 * action_dim)
        self.log_std_min = float(log_std_min)
        self.log_std_max = float(log_std_max)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu, log_std), each [B, A]; log_std in [log_std_min, log_std_max]."""
        mu, raw = self.net(obs).chunk(2, dim=-1)
        # tanh then an affine map: a smooth squash into the range (the reference's).
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (
            torch.tanh(raw) + 1.0
        )
        return mu, log_std

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action [B, A] and its log-probability [B]."""
        mu, log_std = self(obs)
        noise = torch.randn_like(mu)
        pre_tanh = mu + noise * log_std.exp()
        gaussian_log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * LOG_2PI).sum(-1)
        return torch.tanh(pre_tanh), gaussian_log_prob - tanh_log_det(pre_tanh)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """The evaluation action tanh(mu)."""
        mu, _ = self(obs)
        return torch.tanh(mu)


class DoubleCritic(nn.Module):
    """Two Q-networks on concat(obs, action)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden_sizes: list[int]) -> None:
        super().__init__()
        self.q1 = mlp(obs_dim + action_dim, hidden_sizes, 1)
        self.q2 = mlp(obs_dim + action_dim, hidden_sizes, 1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(Q1, Q2), each [B]."""
        x = torch.cat([obs, action], dim=-1)
        return self.q1(x).squeeze(-1), self.q2(x).squeeze(-1)
