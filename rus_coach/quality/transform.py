"""TorchRL transform: quality-network state and reward inside a ``TransformedEnv``.

``QualityTransform`` reads ``image``, ``force`` and the proprioceptive
``observation`` of the scanning env and writes ``observation`` (the chosen
state), ``proprio`` (the env's own observation), ``quality`` (the network's
rating 0..5); with ``reward_source="predicted"`` it also replaces ``reward``
by eq. (2) on that rating and ends episodes when it reaches
``terminate_quality`` (the robot only knows what the network says).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs.transforms import Transform

from rus_coach.envs.ground_truth import Q_MAX
from rus_coach.quality.state import REWARD_SOURCES, QualityState, check_choice, predicted_outcome


class QualityTransform(Transform):
    """Runs the frozen quality network on each step's images (batched).

    Args:
        state: a :class:`QualityState` (network, state choice, eta).
        reward_source: 'predicted' (eq. 2 on the network's rating) or 'ground_truth' (keep the env's).
        terminate_quality: with predicted rewards, end the episode when the rating reaches this
            (None: never; the base env must then not terminate on its own).
    """

    def __init__(self, state: QualityState, reward_source: str = "predicted",
                 terminate_quality: int | None = Q_MAX) -> None:
        check_choice("reward_source", reward_source, REWARD_SOURCES)
        super().__init__(in_keys=["image", "force", "observation"], out_keys=["observation", "quality", "proprio"])
        self.scorer = state
        self.reward_source = reward_source
        self.terminate_quality = terminate_quality

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        proprio = next_tensordict.get("observation")
        out = self.scorer(next_tensordict.get("image"), next_tensordict.get("force"), proprio)
        next_tensordict.set("proprio", proprio)
        next_tensordict.set("observation", out.observation)
        next_tensordict.set("quality", out.quality)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict = self._call(next_tensordict)
        if self.reward_source == "predicted":
            reward, terminated, truncated = predicted_outcome(self.scorer, next_tensordict.get("quality"),
                                                              next_tensordict.get("truncated"), self.terminate_quality)
            next_tensordict.set("reward", reward)
            next_tensordict.set("terminated", terminated)
            next_tensordict.set("truncated", truncated)
            next_tensordict.set("done", terminated | truncated)
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        proprio = observation_spec["observation"]
        batch = proprio.shape[:-1]
        observation_spec["proprio"] = proprio.clone()
        observation_spec["observation"] = Unbounded(
            shape=(*batch, self.scorer.observation_dim(proprio.shape[-1])), dtype=torch.float32,
            device=proprio.device)
        observation_spec["quality"] = Bounded(low=0, high=Q_MAX, shape=(*batch, 1), dtype=torch.int64,
                                              device=proprio.device)
        return observation_spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict)
