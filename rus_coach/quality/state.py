"""The paper's state and reward from images: quality-network features and eq. (2) on its rating.

``QualityState`` turns a batch of (image, force, proprioceptive observation) into
the RL observation, the predicted rating and, when asked, the reward and
termination; the TorchRL transform and the Gymnasium env both use it.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from rus_coach.envs.ground_truth import Q_MAX
from rus_coach.quality.model import QualityNet

STATES = ("quality_features", "ground_truth", "features_and_proprio")
"""RL state choices: network features (paper), proprioceptive ground truth, or both concatenated."""
REWARD_SOURCES = ("predicted", "ground_truth")
"""Rating that eq. (2) uses: the network's (paper) or the ground-truth one."""


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


class StateOutput(NamedTuple):
    observation: torch.Tensor
    """[B, D] (features), [B, 6] (proprio) or [B, D + 6]."""
    quality: torch.Tensor
    """[B, 1] int64 predicted rating 0..5."""


class QualityState:
    """Frozen quality network applied batched to env outputs.

    Args:
        net: the (frozen) quality network.
        state: one of ``STATES``.
        eta: reward bonus at q_max in eq. (2).
    """

    def __init__(self, net: QualityNet, state: str = "quality_features", eta: float = 10.0) -> None:
        check_choice("state", state, STATES)
        self.net = net.eval().requires_grad_(False)
        self._inference = net.for_inference()
        self.state = state
        self.eta = float(eta)

    @property
    def feature_dim(self) -> int:
        return self.net.config.feature_dim

    def observation_dim(self, proprio_dim: int) -> int:
        return {"quality_features": self.feature_dim, "ground_truth": proprio_dim,
                "features_and_proprio": self.feature_dim + proprio_dim}[self.state]

    @torch.no_grad()  # not inference_mode: the outputs are stored and later fed to autograd (SAC)
    def __call__(self, image: torch.Tensor, force: torch.Tensor, proprio: torch.Tensor) -> StateOutput:
        logits_features = self._inference.features(image)
        logits = self._inference.classifier(logits_features)
        quality = self.net.ratings_from_logits(logits, force.reshape(-1), self.net.config.min_contact_force)
        if self.state == "quality_features":
            observation = logits_features
        elif self.state == "ground_truth":
            observation = proprio
        else:
            observation = torch.cat([logits_features, proprio.to(logits_features.dtype)], dim=-1)
        return StateOutput(observation.clone(), quality.reshape(-1, 1).clone())

    def reward(self, quality: torch.Tensor) -> torch.Tensor:
        """Eq. (2) on ratings [B, 1]: eta [q == q_max] + q / q_max, float32."""
        quality = quality.float()
        return self.eta * (quality == Q_MAX).float() + quality / Q_MAX
