"""Reward modification (the paper's eq. 6): r = w_u r_u + w_c r_c + w_Pi r_Pi, with learned weights.

* ``r_u``: the self-supervised reward, eq. (2) on the image quality (what the env returns);
* ``r_c``: the coach reward, a small positive reward for states like those seen on
  coach-preferred trajectories: a Gaussian kernel on the distance, in the RL state
  (feature) space, to the nearest stored coach state, in [0, 1]. It is evaluated when a
  batch is sampled, so the robot's own transitions near coached states earn it too;
* ``r_Pi``: the trajectory reward, minus the mean squared normalised action: large
  changes of pose or force between steps are penalised.

The terms are stored or recomputed separately, never only their sum, so the weights can
change. The weights are learned after each coaching session by maximising the return of
the preferred (coached) trajectory over the robot's own (a Bradley-Terry likelihood over
all pairs so far), kept positive and normalised to a mean of 1: ``w = 3 softmax(theta)``.
"""

from __future__ import annotations

import torch

TERMS = ("r_u", "r_c", "r_pi")


def smoothness_reward(action: torch.Tensor) -> torch.Tensor:
    """r_Pi [B]: minus the mean squared normalised action (per-step change of the targets)."""
    return -(action**2).mean(-1)


class CoachReward:
    """Coach-state bank, the reward terms and their learned weights.

    Args:
        max_bank: most coach states kept for r_c (a seeded random subset beyond that).
        prior: L2 pull of the weight logits towards equal weights (keeps the fit well posed).
        seed: seed of the bank subsampling.
    """

    def __init__(self, max_bank: int = 2048, prior: float = 0.01, seed: int = 0) -> None:
        if max_bank < 1 or prior < 0:
            raise ValueError("CoachReward needs max_bank >= 1 and prior >= 0")
        self.max_bank, self.prior = max_bank, prior
        self.generator = torch.Generator().manual_seed(seed)
        self.bank = torch.zeros(0, 0)
        self.sigma = 1.0
        self.logits = torch.zeros(len(TERMS))
        self.pairs: list[tuple[torch.Tensor, torch.Tensor]] = []

    @property
    def weights(self) -> torch.Tensor:
        """(w_u, w_c, w_Pi), positive with mean 1."""
        return len(TERMS) * torch.softmax(self.logits, 0)

    def add_coach_states(self, features: torch.Tensor) -> None:
        """Store states of a coach-preferred trajectory (RL-state features [N, D])."""
        features = features.detach().float().reshape(len(features), -1)
        bank = features if self.bank.numel() == 0 else torch.cat([self.bank, features])
        if len(bank) > self.max_bank:
            bank = bank[torch.randperm(len(bank), generator=self.generator)[: self.max_bank]]
        self.bank = bank
        if len(bank) > 1:  # kernel width: median distance between stored coach states
            distances = torch.cdist(bank, bank)
            self.sigma = float(distances[distances > 0].median()) if (distances > 0).any() else 1.0

    def coach_reward(self, features: torch.Tensor) -> torch.Tensor:
        """r_c [B] in [0, 1]: exp(-d^2 / (2 sigma^2)) with d the distance to the nearest coach state."""
        features = features.detach().float().reshape(len(features), -1)
        if self.bank.numel() == 0:
            return torch.zeros(len(features))
        nearest = torch.cdist(features, self.bank).min(dim=1).values
        return torch.exp(-0.5 * (nearest / self.sigma) ** 2)

    def terms(self, reward_u: torch.Tensor, next_features: torch.Tensor, action: torch.Tensor,
              coach_reward: torch.Tensor | None = None) -> torch.Tensor:
        """[B, 3] (r_u, r_c, r_Pi) of transitions; ``coach_reward``: their r_c if already known (e.g. cached)."""
        r_c = self.coach_reward(next_features) if coach_reward is None else coach_reward
        return torch.stack([reward_u.reshape(-1).float(), r_c, smoothness_reward(action.float())], dim=-1)

    def combined(self, terms: torch.Tensor) -> torch.Tensor:
        """Eq. (6): [B, 1] weighted sum of the terms."""
        return (terms @ self.weights).unsqueeze(-1)

    def add_preference(self, preferred: torch.Tensor, other: torch.Tensor) -> None:
        """Record that the trajectory with step terms ``preferred`` [T, 3] beat ``other`` [T', 3]."""
        self.pairs.append((preferred.detach().float(), other.detach().float()))

    def fit_weights(self, steps: int = 300, lr: float = 0.05) -> float:
        """Maximise sum log sigmoid(R_w(preferred) - R_w(other)) over the pairs; returns the final likelihood."""
        if not self.pairs:
            return float("nan")
        gaps = torch.stack([p.sum(0) - o.sum(0) for p, o in self.pairs])   # [P, 3] return differences per term
        scale = gaps.abs().mean().clamp_min(1e-6)
        logits = self.logits.clone().requires_grad_(True)
        optimiser = torch.optim.Adam([logits], lr=lr)
        for _ in range(steps):
            weights = len(TERMS) * torch.softmax(logits, 0)
            log_likelihood = torch.nn.functional.logsigmoid(gaps @ weights / scale).mean()
            loss = -log_likelihood + self.prior * (logits**2).sum()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        self.logits = logits.detach()
        return float(log_likelihood.detach())

    def state_dict(self) -> dict:
        return {"bank": self.bank, "sigma": self.sigma, "logits": self.logits,
                "preferred": [p for p, _ in self.pairs], "other": [o for _, o in self.pairs],
                "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self.bank, self.sigma, self.logits = state["bank"], float(state["sigma"]), state["logits"]
        self.pairs = list(zip(state["preferred"], state["other"]))
        self.generator.set_state(state["generator"])
