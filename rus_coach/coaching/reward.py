"""Reward modification (the paper's eq. 6): r = w_u r_u + w_c r_c + w_Pi r_Pi, with learned weights.

* ``r_u``: the self-supervised reward, eq. (2) on the image quality (what the env returns);
* ``r_c``: the coach reward, a small positive reward for states like the ones coaching
  led to: a Gaussian kernel on the distance, in the RL state (feature) space, to the
  nearest stored coach state, in [0, 1]. It is evaluated on any transition (R's too),
  so the robot's own transitions near coached states earn it;
* ``r_Pi``: the trajectory reward, minus the mean squared normalised action: large
  changes of pose or force between steps are penalised.

The stored coach states are, of each session's preferred segment, the states
with its best image, i.e. where the coach led the robot; the kernel width is
``width`` times the median distance between consecutive states of the preferred
segments (one coached step in feature space). (This project's first version kept
every state of the segments, which start where the robot still scanned badly:
r_c came out at 0.97-0.99 for images rated 1 to 4 alike, a constant bonus per
step rather than a pull; docs/coaching.md.)

The terms are stored or recomputed separately, never only their sum, so the weights
can change. The weights are learned after each coaching session by maximising the
return of the preferred (coached) trajectory over the robot's own (a Bradley-Terry
likelihood over all pairs so far): w_u = 1, so that eq. (2)'s scale, the one the
critics learnt before the first session, stays, and w_c, w_Pi in (0, max_aux_weight)
(a "small" reward: by default at most one rating step of eq. 2, 1 / q_max). (The
first version learnt all three with a mean of 1, under which w_u moved between 0.2
and 2.5 from session to session.)
"""

from __future__ import annotations

import torch

from rus_coach.coaching.config import MAX_AUX_WEIGHT

TERMS = ("r_u", "r_c", "r_pi")
PRIOR_FRACTION = 0.1
"""w_c and w_Pi before any preference, and where the fit's L2 prior pulls them: a tenth of their bound."""


def smoothness_reward(action: torch.Tensor) -> torch.Tensor:
    """r_Pi [B]: minus the mean squared normalised action (per-step change of the targets)."""
    return -(action**2).mean(-1)


class CoachReward:
    """Coach-state bank, the reward terms and their learned weights.

    Args:
        max_bank: most coach states kept for r_c (a seeded random subset beyond that).
        prior: L2 pull of the weight logits towards their initial value (keeps the fit well posed).
        seed: seed of the bank subsampling.
        width: kernel width of r_c in coached steps (see the module docstring).
        max_aux_weight: upper bound of w_c and w_Pi.
        coach_term: whether eq. (6) has r_c (False: w_c = 0, the r_c ablation).
    """

    def __init__(
        self,
        *,
        width: float,
        max_aux_weight: float = MAX_AUX_WEIGHT,
        max_bank: int = 2048,
        prior: float = 0.01,
        seed: int = 0,
        coach_term: bool = True,
    ) -> None:
        if max_bank < 1 or prior < 0 or not width > 0 or not max_aux_weight > 0:
            raise ValueError("CoachReward needs max_bank >= 1, prior >= 0, width > 0 and max_aux_weight > 0")
        self.max_bank, self.prior, self.width, self.max_aux_weight = max_bank, prior, width, max_aux_weight
        self.aux_on = torch.tensor([1.0 if coach_term else 0.0, 1.0])  # (w_c, w_Pi) in use
        self.generator = torch.Generator().manual_seed(seed)
        self.bank = torch.zeros(0, 0)
        self.step_distances = torch.zeros(0)
        self.sigma = 1.0
        self.prior_logits = torch.full((len(TERMS),), float(torch.logit(torch.tensor(PRIOR_FRACTION))))
        self.logits = self.prior_logits.clone()
        self.pairs: list[tuple[torch.Tensor, torch.Tensor]] = []

    def weights_of(self, logits: torch.Tensor) -> torch.Tensor:
        """(w_u, w_c, w_Pi) of ``logits``: w_u = 1, w_c and w_Pi in (0, max_aux_weight) (w_c = 0 without r_c)."""
        return torch.cat([torch.ones(1), self.aux_on * self.max_aux_weight * torch.sigmoid(logits[1:])])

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
        kept = features[quality == quality.max()]
        bank = kept if self.bank.numel() == 0 else torch.cat([self.bank, kept])
        if len(bank) > self.max_bank:
            bank = bank[torch.randperm(len(bank), generator=self.generator)[: self.max_bank]]
        self.bank = bank
        coached_step = float(self.step_distances.median()) if len(self.step_distances) else 1.0
        self.sigma = self.width * coached_step

    def coach_reward(self, features: torch.Tensor, reward_u: torch.Tensor | None = None) -> torch.Tensor:
        """r_c [B] in [0, 1]: exp(-d^2 / (2 sigma^2)) with d the distance to the nearest coach state, and 0 where
        the probe has no contact (``reward_u`` = 0, eq. 2's no-contact reward), as for eq. (2) itself."""
        features = features.detach().float().reshape(len(features), -1)
        if self.bank.numel() == 0:
            return torch.zeros(len(features))
        nearest = torch.cdist(features, self.bank).min(dim=1).values
        r_c = torch.exp(-0.5 * (nearest / self.sigma) ** 2)
        return r_c if reward_u is None else r_c * (reward_u.detach().reshape(-1) > 0)

    def terms(
        self,
        reward_u: torch.Tensor,
        next_features: torch.Tensor,
        action: torch.Tensor,
        coach_reward: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """[B, 3] (r_u, r_c, r_Pi) of transitions; ``coach_reward``: their r_c if already known (e.g. cached)."""
        r_c = self.coach_reward(next_features, reward_u) if coach_reward is None else coach_reward
        return torch.stack([reward_u.reshape(-1).float(), r_c, smoothness_reward(action.float())], dim=-1)

    def combined(self, terms: torch.Tensor) -> torch.Tensor:
        """Eq. (6): [B, 1] weighted sum of the terms, row by row in the order w_u r_u + w_c r_c + w_Pi r_Pi (elementwise
        products and sums, so that a row's reward does not depend on the rows computed with it: a per-row cache of it
        equals the per-batch value bit for bit)."""
        w = self.weights
        return (terms[:, 0] * w[0] + terms[:, 1] * w[1] + terms[:, 2] * w[2]).unsqueeze(-1)

    def add_preference(self, preferred: torch.Tensor, other: torch.Tensor) -> None:
        """Record that the trajectory with step terms ``preferred`` [T, 3] beat ``other`` [T', 3]."""
        self.pairs.append((preferred.detach().float(), other.detach().float()))

    def fit_weights(self, steps: int = 100) -> float:
        """Maximise sum log sigmoid(R_w(preferred) - R_w(other)) over the pairs, minus a small L2 pull of the
        logits towards the prior (``PRIOR_FRACTION``), to convergence (L-BFGS: two parameters, a smooth
        objective); returns the final mean log-likelihood per pair. The evidence grows with the pairs, the
        prior does not: preferences that r_u alone explains leave w_c and w_Pi near the prior, preferences only
        the coach reward explains raise w_c towards its bound, the more so the more sessions agree."""
        if not self.pairs:
            return float("nan")
        gaps = torch.stack([p.sum(0) - o.sum(0) for p, o in self.pairs])  # [P, 3] return differences per term
        scale = gaps.abs().mean().clamp_min(1e-6)
        logits = self.logits.clone().requires_grad_(True)
        optimiser = torch.optim.LBFGS([logits], lr=1.0, max_iter=steps, line_search_fn="strong_wolfe")

        def objective() -> torch.Tensor:
            optimiser.zero_grad()
            log_likelihood = torch.nn.functional.logsigmoid(gaps @ self.weights_of(logits) / scale).sum()
            loss = -log_likelihood + self.prior * ((logits - self.prior_logits) ** 2).sum()
            loss.backward()
            return loss

        optimiser.step(objective)
        self.logits = logits.detach()
        return float(torch.nn.functional.logsigmoid(gaps @ self.weights / scale).mean())

    def margin(self, preferred: torch.Tensor, other: torch.Tensor) -> float:
        """R_w(preferred) - R_w(other) under the current weights: how clearly eq. (6) ranks a pair."""
        return float((preferred.sum(0) - other.sum(0)) @ self.weights)

    def state_dict(self) -> dict:
        return {
            "bank": self.bank,
            "sigma": self.sigma,
            "logits": self.logits,
            "step_distances": self.step_distances,
            "preferred": [p for p, _ in self.pairs],
            "other": [o for _, o in self.pairs],
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.bank, self.sigma, self.logits = state["bank"], float(state["sigma"]), state["logits"]
        self.step_distances = state["step_distances"]
        self.pairs = list(zip(state["preferred"], state["other"]))
        self.generator.set_state(state["generator"])
