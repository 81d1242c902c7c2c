"""The critic and the running value normaliser (torch, training only)."""

from __future__ import annotations

import torch
from torch import nn

from swarm_isac.policies.actor import mlp


class Critic(nn.Module):
    """Centralised value V(s) on the global state: (..., state_dim) -> (...,)."""

    def __init__(self, state_dim: int, hidden: list[int]):
        super().__init__()
        self.v = mlp(state_dim, hidden, 1, out_gain=1.0)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.v(state).squeeze(-1)


class ValueNorm(nn.Module):
    """Running mean and variance of the value targets (exact, parallel Welford update).

    The critic predicts normalised values; ``denormalize`` maps them back to return units.
    """

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("count", torch.tensor(1e-4, dtype=torch.float64))
        self.register_buffer("mean", torch.tensor(0.0, dtype=torch.float64))
        self.register_buffer("var", torch.tensor(1.0, dtype=torch.float64))

    def update(self, x: torch.Tensor) -> None:
        x = x.detach().double().flatten()
        n, mean, var = x.numel(), x.mean(), x.var(unbiased=False)
        total = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.var = (self.var * self.count + var * n + delta**2 * self.count * n / total) / total
        self.count = total

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return ((x.double() - self.mean) / self.var.clamp_min(1e-8).sqrt()).float()

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x.double() * self.var.clamp_min(1e-8).sqrt() + self.mean).float()
