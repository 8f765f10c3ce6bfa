"""Reward modification (the paper's eq. 6): r = w_u r_u + w_c r_c + w_Pi r_Pi, with learned weights.

* ``r_u``: the self-supervised reward, eq. (2) on the image quality (what the env returns);
* ``r_c``: the coach reward, a small positive reward for states like the ones coaching
  led to: a Gaussian kernel on the distance, in the RL state (feature) space, to the
  nearest stored coach state, in [0, 1]. It is evaluated on any transition (R's too),
  so the robot's own transitions near coached states earn it;
* ``r_Pi``: the trajectory reward, minus the mean squared normalised action: large
  changes of pose or force between steps are penalised.

Which coach states are stored (``bank_states``): ``desired`` (default) keeps, of each
session's preferred segment, the states with its best image, i.e. where the coach
led the robot; the kernel width is ``width`` times the median distance between
consecutive states of the preferred segments (one coached step in feature space).
``preferred`` keeps every state of the segments with the width set to the median
distance between stored states (this project's first version): the segments start
where the robot still scanned badly, so every state the robot visits lies near
some stored state and r_c came out at 0.97-0.99 for images rated 1 to 4 alike, a
constant bonus per step rather than a pull (docs/coaching.md).

The terms are stored or recomputed separately, never only their sum, so the weights
can change. The weights are learned after each coaching session by maximising the
return of the preferred (coached) trajectory over the robot's own (a Bradley-Terry
likelihood over all pairs so far), kept positive. ``weighting``: ``anchored``
(default) fixes w_u = 1, so that eq. (2)'s scale, the one the critics learnt before
the first session, stays, and keeps w_c, w_Pi in (0, max_aux_weight) (a "small"
reward: by default at most one rating step of eq. 2, 1 / q_max);
``mean_one`` normalises all three to a mean of 1 (``w = 3 softmax(theta)``; the first
version, under which w_u moved between 0.2 and 2.5 from session to session).
"""

from __future__ import annotations

import torch

from rus_coach.envs.ground_truth import Q_MAX

TERMS = ("r_u", "r_c", "r_pi")
BANK_STATES = ("desired", "preferred")
WEIGHTINGS = ("anchored", "mean_one")


def smoothness_reward(action: torch.Tensor) -> torch.Tensor:
    """r_Pi [B]: minus the mean squared normalised action (per-step change of the targets)."""
    return -(action**2).mean(-1)


class CoachReward:
    """Coach-state bank, the reward terms and their learned weights.

    Args:
        max_bank: most coach states kept for r_c (a seeded random subset beyond that).
        prior: L2 pull of the weight logits towards their initial value (keeps the fit well posed).
        seed: seed of the bank subsampling.
        bank_states: ``desired`` or ``preferred`` (see the module docstring).
        width: kernel width of r_c in units of the reference distance (see the module docstring).
        weighting: ``anchored`` or ``mean_one`` (see the module docstring).
        max_aux_weight: upper bound of w_c and w_Pi under ``anchored``.
    """

    def __init__(self, max_bank: int = 2048, prior: float = 0.01, seed: int = 0, bank_states: str = "desired",
                 width: float = 1.0, weighting: str = "anchored", max_aux_weight: float = 1.0 / Q_MAX) -> None:
        if max_bank < 1 or prior < 0 or not width > 0 or not max_aux_weight > 0:
            raise ValueError("CoachReward needs max_bank >= 1, prior >= 0, width > 0 and max_aux_weight > 0")
        if bank_states not in BANK_STATES:
            raise ValueError(f"bank_states={bank_states!r} is not one of {list(BANK_STATES)}")
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting={weighting!r} is not one of {list(WEIGHTINGS)}")
        self.max_bank, self.prior, self.width = max_bank, prior, width
        self.bank_states, self.weighting, self.max_aux_weight = bank_states, weighting, max_aux_weight
        self.generator = torch.Generator().manual_seed(seed)
        self.bank = torch.zeros(0, 0)
        self.step_distances = torch.zeros(0)
        self.sigma = 1.0
        self.logits = torch.zeros(len(TERMS))
        self.pairs: list[tuple[torch.Tensor, torch.Tensor]] = []

    def weights_of(self, logits: torch.Tensor) -> torch.Tensor:
        """(w_u, w_c, w_Pi) of ``logits``: positive; w_u = 1 (``anchored``) or a mean of 1 (``mean_one``)."""
        if self.weighting == "mean_one":
            return len(TERMS) * torch.softmax(logits, 0)
        return torch.cat([torch.ones(1), self.max_aux_weight * torch.sigmoid(logits[1:])])

    @property
    def weights(self) -> torch.Tensor:
        """The current (w_u, w_c, w_Pi)."""
        return self.weights_of(self.logits)

    def add_segment(self, features: torch.Tensor, quality: torch.Tensor) -> None:
        """Store the coach states of one preferred segment: RL-state features [T, D], image ratings [T]."""
        features = features.detach().float().reshape(len(features), -1)
        quality = torch.as_tensor(quality).reshape(-1)
        if len(features) != len(quality) or len(features) == 0:
            raise ValueError("add_segment needs one rating per state, at least one state")
        if len(features) > 1:
            steps = (features[1:] - features[:-1]).norm(dim=-1)
            self.step_distances = torch.cat([self.step_distances, steps])
        kept = features if self.bank_states == "preferred" else features[quality == quality.max()]
        bank = kept if self.bank.numel() == 0 else torch.cat([self.bank, kept])
        if len(bank) > self.max_bank:
            bank = bank[torch.randperm(len(bank), generator=self.generator)[: self.max_bank]]
        self.bank = bank
        self.sigma = self.width * self._reference_distance()

    def _reference_distance(self) -> float:
        if self.bank_states == "desired":  # one coached step
            return float(self.step_distances.median()) if len(self.step_distances) else 1.0
        distances = torch.cdist(self.bank, self.bank)  # the first version: the spread of the bank
        return float(distances[distances > 0].median()) if (distances > 0).any() else 1.0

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
            log_likelihood = torch.nn.functional.logsigmoid(gaps @ self.weights_of(logits) / scale).mean()
            loss = -log_likelihood + self.prior * (logits**2).sum()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        self.logits = logits.detach()
        return float(log_likelihood.detach())

    def state_dict(self) -> dict:
        return {"bank": self.bank, "sigma": self.sigma, "logits": self.logits, "step_distances": self.step_distances,
                "preferred": [p for p, _ in self.pairs], "other": [o for _, o in self.pairs],
                "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self.bank, self.sigma, self.logits = state["bank"], float(state["sigma"]), state["logits"]
        self.step_distances = state.get("step_distances", torch.zeros(0))  # absent before the "desired" bank
        self.pairs = list(zip(state["preferred"], state["other"]))
        self.generator.set_state(state["generator"])
