"""The actor network of a learned policy: a Gaussian over raw actions (torch)."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.distributions import Normal


def mlp(in_dim: int, hidden: list[int], out_dim: int, out_gain: float) -> nn.Sequential:
    """Tanh MLP with orthogonal weights (gain sqrt 2, last layer ``out_gain``), zero biases."""
    layers: list[nn.Module] = []
    sizes = [in_dim, *hidden]
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [_init(nn.Linear(a, b), np.sqrt(2.0)), nn.Tanh()]
    layers.append(_init(nn.Linear(sizes[-1], out_dim), out_gain))
    return nn.Sequential(*layers)


def _init(layer: nn.Linear, gain: float) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


class Actor(nn.Module):
    """Gaussian policy pi(a | o): mean from an MLP, state-independent learned log-std.

    obs: (..., obs_dim) float32 -> Normal over (..., act_dim).
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], log_std_init: float):
        super().__init__()
        self.mean = mlp(obs_dim, hidden, act_dim, out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def dist(self, obs: torch.Tensor) -> Normal:
        mean = self.mean(obs)
        return Normal(mean, self.log_std.exp().expand_as(mean))

    def log_prob(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Sum of per-dimension log-densities, shape (...,)."""
        return self.dist(obs).log_prob(action).sum(-1)
