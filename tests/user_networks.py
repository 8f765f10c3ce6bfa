"""A user's own SAC networks, named by ``agent.actor._target_`` / ``agent.critic._target_`` in the CLI tests."""

import torch
from torch import nn


class BilinearCritic(nn.Module):
    """Q(s, a) = a^T W s + v^T s + b: not a TorchRL MLP, so the SAC terms take TorchRL's own code."""

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        self.state = nn.LazyLinear(width)
        self.action = nn.LazyLinear(width)
        self.calls = 0

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        return (torch.tanh(self.state(observation)) * self.action(action)).sum(-1, keepdim=True)


class GatedActor(nn.Module):
    """observation -> (loc, scale) through one gated layer: a user's own actor body (made tanh-Normal by rus_coach)."""

    def __init__(self, action_spec, width: int = 8) -> None:
        super().__init__()
        self.gate, self.value = nn.LazyLinear(width), nn.LazyLinear(width)
        self.head = nn.Linear(width, 2 * action_spec.shape[-1])

    def forward(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, scale = self.head(torch.sigmoid(self.gate(observation)) * self.value(observation)).chunk(2, -1)
        return loc, nn.functional.softplus(scale) + 1e-3
