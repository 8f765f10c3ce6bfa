"""The paper's state and reward from images: quality-network features and eq. (2) on its rating.

``QualityState`` turns a batch of (image, force, proprioceptive observation) into
the RL observation, the predicted rating and, when asked, the reward and
termination; the TorchRL transform and the Gymnasium env both use it.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from rus_coach.sim.ground_truth import Q_MAX
from rus_coach.quality import REWARD_SOURCES, STATES
from rus_coach.quality.model import QualityNet

__all__ = ["REWARD_SOURCES", "STATES", "QualityState", "StateOutput", "check_choice"]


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
        return {
            "quality_features": self.feature_dim,
            "ground_truth": proprio_dim,
            "features_and_proprio": self.feature_dim + proprio_dim,
        }[self.state]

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


def quality_setup(config, state: str, reward_source: str, quality_checkpoint: str | None = None):
    """Shared by ``make_env`` and the Gymnasium env: the scorer and the base-env config for a state/reward choice.

    Returns ``(config, scorer, terminate_quality)``: ``scorer`` is None when both choices are
    'ground_truth' (the simulator alone); with predicted rewards the base env's own
    ground-truth termination is switched off and ``terminate_quality`` is what the
    predicted rating must reach (the robot only knows what the network says).
    """
    from dataclasses import replace

    check_choice("state", state, STATES)
    check_choice("reward_source", reward_source, REWARD_SOURCES)
    terminate_quality = config.task.terminate_quality
    if state == "ground_truth" and reward_source == "ground_truth":
        return config, None, terminate_quality
    from rus_coach.quality.pretrained import load_pretrained, load_quality_net

    net = load_quality_net(quality_checkpoint) if quality_checkpoint else load_pretrained()
    if config.image_size != net.config.image_size:
        raise ValueError(
            f"image_size must be {net.config.image_size} for this quality network "
            f"(trained on {net.config.image_size} x {net.config.image_size} images), "
            f"got {config.image_size}"
        )
    if reward_source == "predicted":
        config = replace(config, task=replace(config.task, terminate_quality=None))
    return config, QualityState(net, state, config.task.eta), terminate_quality


def predicted_outcome(
    scorer: QualityState, quality: torch.Tensor, truncated: torch.Tensor, terminate_quality: int | None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Eq. (2) reward, terminated and truncated [B, 1] on the predicted rating ``quality`` [B, 1]."""
    terminated = torch.zeros_like(truncated) if terminate_quality is None else quality >= terminate_quality
    return scorer.reward(quality), terminated, truncated & ~terminated


def reward_rating(transitions) -> torch.Tensor:
    """The rating [..., 1] that the reward (and termination) of ``transitions`` was computed on: the quality
    network's ``("next", "quality")`` where it rates the images, else the ground truth's ``quality_gt``."""
    key = ("next", "quality") if ("next", "quality") in transitions.keys(True) else ("next", "quality_gt")
    return transitions[key]
