"""TD-MPC2's small numeric helpers: symlog, discrete (two-hot) regression and SimNorm.

Rewards and values are regressed as a categorical distribution over ``num_bins`` evenly spaced
bins in *symlog* space, ``[vmin, vmax]``; a scalar becomes a two-hot target (its mass split between
the two nearest bins) and a distribution becomes a scalar by its expectation, mapped back with
``symexp``. This makes the losses invariant to the reward scale of the task.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def symlog(x: torch.Tensor) -> torch.Tensor:
    """``sign(x) * log(1 + |x|)``: compresses large magnitudes, near-identity around 0."""
    return torch.sign(x) * torch.log1p(x.abs())


def symexp(x: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`symlog`."""
    return torch.sign(x) * torch.expm1(x.abs())


def bin_values(num_bins: int, vmin: float, vmax: float, device=None) -> torch.Tensor:
    """The bin centres ``[num_bins]`` in symlog space."""
    return torch.linspace(vmin, vmax, num_bins, device=device)


def two_hot(x: torch.Tensor, num_bins: int, vmin: float, vmax: float) -> torch.Tensor:
    """Scalars ``[...]`` to two-hot targets ``[..., num_bins]`` over ``symlog(x)`` clamped to ``[vmin, vmax]``."""
    bin_size = (vmax - vmin) / (num_bins - 1)
    pos = ((symlog(x).clamp(vmin, vmax) - vmin) / bin_size).clamp(0, num_bins - 1)  # fractional bin index
    lower = pos.floor().clamp(max=num_bins - 2)  # the top bin is reached as lower = num_bins - 2, frac = 1
    frac = (pos - lower).unsqueeze(-1)
    lower = lower.long().unsqueeze(-1)
    target = torch.zeros(*x.shape, num_bins, device=x.device, dtype=x.dtype)
    target.scatter_(-1, lower, 1 - frac)
    target.scatter_add_(-1, lower + 1, frac)
    return target


def two_hot_inv(logits: torch.Tensor, vmin: float, vmax: float) -> torch.Tensor:
    """Logits ``[..., num_bins]`` to scalars ``[...]``: ``symexp`` of the expected bin value."""
    bins = bin_values(logits.shape[-1], vmin, vmax, device=logits.device).to(logits.dtype)
    return symexp(F.softmax(logits, dim=-1) @ bins)


def soft_ce(logits: torch.Tensor, target: torch.Tensor, vmin: float, vmax: float) -> torch.Tensor:
    """Cross-entropy ``[...]`` between logits ``[..., num_bins]`` and the two-hot encoding of scalars ``[...]``."""
    target = two_hot(target, logits.shape[-1], vmin, vmax)
    return -(target * F.log_softmax(logits, dim=-1)).sum(-1)


def simnorm(x: torch.Tensor, group_dim: int = 8, temperature: float = 1.0) -> torch.Tensor:
    """Softmax over consecutive groups of ``group_dim`` features: each group lies on a simplex."""
    shape = x.shape
    x = x.reshape(*shape[:-1], shape[-1] // group_dim, group_dim)
    return F.softmax(x / temperature, dim=-1).reshape(shape)


class SimNorm(nn.Module):
    """:func:`simnorm` as a layer (the last activation of the encoder and the dynamics)."""

    def __init__(self, group_dim: int = 8, temperature: float = 1.0):
        super().__init__()
        self.group_dim = group_dim
        self.temperature = temperature

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return simnorm(x, self.group_dim, self.temperature)

    def extra_repr(self) -> str:
        return f"group_dim={self.group_dim}, temperature={self.temperature}"


def squashed_gaussian(
    mean: torch.Tensor, log_std: torch.Tensor, noise: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """A ``tanh``-squashed Gaussian sample ``[..., A]`` and its log-probability ``[...]``.

    ``noise`` is a standard normal draw of the same shape; the ``tanh`` change of variables is
    accounted for so that ``-log_prob`` estimates the entropy of the squashed distribution.
    """
    pre_tanh = mean + log_std.exp() * noise
    log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    action = torch.tanh(pre_tanh)
    # log(1 - tanh(u)^2) written stably: 2 * (log 2 - u - softplus(-2u))
    log_prob = log_prob - (2 * (math.log(2.0) - pre_tanh - F.softplus(-2 * pre_tanh))).sum(-1)
    return action, log_prob
