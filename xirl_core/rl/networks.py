"""SAC's networks: ReLU MLPs with orthogonal weights and zero biases (docs/design/rl.md).

- ``SquashedGaussianActor``: obs -> a diagonal Gaussian over pre-tanh actions, its
  log-std squashed smoothly into [log_std_min, log_std_max]; actions are tanh of a
  sample, so they lie in (-1, 1), the env's action box.
- ``DoubleCritic``: two independent Q(obs, action) MLPs (clipped double Q).

Precision: parameters are fp32. Under ``torch.autocast("cpu", dtype=torch.bfloat16)``
(SAC's ``precision="bf16"``) the MLPs run their matrix products in bf16 (AMX units),
through ``mlp_forward``: one oneDNN call per layer with the bias and the ReLU fused in,
and a hand-written backward (the values are those of autocast's ``nn.Linear``; an
update of the paper's networks takes ~15% less time) on a CPU with bf16 units; on one
without, autocast's ``nn.Linear`` (oneDNN refuses the fused bf16 call there). Every
network output is cast back to fp32, so the distribution math (log-std squash, tanh log-det,
log-probabilities) and the losses stay in fp32.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from xirl_core.models.precision import cpu_has_bf16_units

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


# oneDNN's fused linear (+ post-op), the kernel inductor uses on CPU; absent from
# builds without mkldnn, where mlp_forward falls back to autocast's nn.Linear.
_LINEAR_POINTWISE = getattr(torch.ops.mkldnn, "_linear_pointwise", None)


class _LinearBF16(torch.autograd.Function):
    """bf16 ``relu?(x W^T + b)`` in one oneDNN call; fp32 gradients for fp32 W and b.

    Forward casts W and b to bf16 (as autocast does, once per call); backward gives
    dW = g^T x and db = sum(g) in bf16 (cast to fp32, as autocast does),
    and dx in x's dtype.
    """

    @staticmethod
    def forward(ctx, x, weight, bias, relu):
        x16 = x.to(torch.bfloat16)
        w16 = weight.to(torch.bfloat16)
        post_op = "relu" if relu else "none"
        y = _LINEAR_POINTWISE(x16, w16, bias.to(torch.bfloat16), post_op, [], "")
        ctx.relu = relu
        ctx.dtypes = (x.dtype, weight.dtype, bias.dtype)
        ctx.save_for_backward(x16, w16, y if relu else None)
        return y

    @staticmethod
    def backward(ctx, grad_out):
        x16, w16, y = ctx.saved_tensors
        g = grad_out.to(torch.bfloat16)
        if ctx.relu:  # y > 0 exactly where the pre-activation is
            g = torch.ops.aten.threshold_backward(g, y, 0)
        need_x, need_w, need_b, _ = ctx.needs_input_grad
        x_dtype, w_dtype, b_dtype = ctx.dtypes
        grad_x = (g @ w16).to(x_dtype) if need_x else None
        grad_w = torch.mm(g.t(), x16).to(w_dtype) if need_w else None
        grad_b = g.sum(0).to(b_dtype) if need_b else None
        return grad_x, grad_w, grad_b, None


def _fused_bf16_available() -> bool:
    """oneDNN's fused linear and a CPU with bf16 units: oneDNN has no bf16 inner-product
    primitive for one without (an AMD EPYC without AVX512-BF16 refuses the call)."""
    return _LINEAR_POINTWISE is not None and cpu_has_bf16_units()


def _fused_bf16() -> bool:
    return (
        _fused_bf16_available()
        and torch.is_autocast_enabled("cpu")
        and torch.get_autocast_dtype("cpu") == torch.bfloat16
    )


def mlp_forward(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` for an ``mlp``; for a [B, D] input under CPU bf16 autocast, through
    fused bf16 layers (the output is then bf16, like autocast's)."""
    if x.device.type != "cpu" or x.dim() != 2 or not _fused_bf16():
        return net(x)
    layers = list(net)
    i = 0
    while i < len(layers):
        linear = layers[i]
        relu = i + 1 < len(layers) and isinstance(layers[i + 1], nn.ReLU)
        x = _LinearBF16.apply(x, linear.weight, linear.bias, relu)
        i += 2 if relu else 1
    return x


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
        """(mu, log_std), each [B, A], fp32; log_std in [log_std_min, log_std_max]."""
        mu, raw = mlp_forward(self.net, obs).float().chunk(2, dim=-1)
        # tanh then an affine map: a smooth squash into the range (the reference's).
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (
            torch.tanh(raw) + 1.0
        )
        return mu, log_std

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action [B, A] and its log-probability [B], fp32."""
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
        """(Q1, Q2), each [B], fp32."""
        x = torch.cat([obs, action], dim=-1)
        return (
            mlp_forward(self.q1, x).squeeze(-1).float(),
            mlp_forward(self.q2, x).squeeze(-1).float(),
        )
