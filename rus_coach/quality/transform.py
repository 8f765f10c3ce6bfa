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

from rus_coach.sim.ground_truth import Q_MAX
from rus_coach.quality.state import REWARD_SOURCES, QualityState, StateOutput, check_choice, predicted_outcome


class QualityTransform(Transform):
    """Runs the frozen quality network on each step's images (batched).

    Args:
        state: a :class:`QualityState` (network, state choice, eta).
        reward_source: 'predicted' (eq. 2 on the network's rating) or 'ground_truth' (keep the env's).
        terminate_quality: with predicted rewards, end the episode when the rating reaches this
            (None: never; the base env must then not terminate on its own).
    """

    def __init__(
        self, state: QualityState, reward_source: str = "predicted", terminate_quality: int | None = Q_MAX
    ) -> None:
        check_choice("reward_source", reward_source, REWARD_SOURCES)
        super().__init__(in_keys=["image", "force", "observation"], out_keys=["observation", "quality", "proprio"])
        self.scorer = state
        self._last_scored: tuple | None = None  # ((image, force, proprio), output) of the last batch scored
        self.reward_source = reward_source
        self.terminate_quality = terminate_quality

    def _call(self, next_tensordict: TensorDictBase, reuse_unchanged: bool = False) -> TensorDictBase:
        proprio = next_tensordict.get("observation")
        out = self._scored(next_tensordict.get("image"), next_tensordict.get("force"), proprio, reuse_unchanged)
        next_tensordict.set("proprio", proprio)
        next_tensordict.set("observation", out.observation)
        next_tensordict.set("quality", out.quality)
        return next_tensordict

    def _scored(
        self, image: torch.Tensor, force: torch.Tensor, proprio: torch.Tensor, reuse_unchanged: bool
    ) -> StateOutput:
        """The scorer's output for a batch; with ``reuse_unchanged``, rows whose image, force and proprio are
        those scored last keep their output (a partial reset runs the network only on the cells it placed; a
        step moves every cell, so it scores them all)."""
        last = self._last_scored
        inputs = (image, force, proprio)
        rows = None
        if (
            reuse_unchanged
            and last is not None
            and image.dim() >= 2
            and all(a.shape == b.shape for a, b in zip(inputs, last[0]))
        ):
            changed = torch.zeros(image.shape[0], dtype=torch.bool, device=image.device)
            for now, before in zip(inputs, last[0]):
                changed |= (now != before).flatten(1).any(1)
            rows = changed.nonzero().squeeze(-1)
        if rows is None or len(rows) == image.shape[0]:
            out = self.scorer(image, force, proprio)
        else:
            observation, quality = last[1].observation.clone(), last[1].quality.clone()
            if len(rows):
                fresh = self.scorer(image[rows], force[rows], proprio[rows])
                observation[rows], quality[rows] = fresh.observation, fresh.quality
            out = StateOutput(observation, quality)
        self._last_scored = (
            tuple(t.clone() for t in inputs),
            StateOutput(out.observation.clone(), out.quality.clone()),
        )
        return out

    def scores_state(self) -> dict | None:
        """The last batch scored and its output (what a partial reset reuses), for a checkpoint."""
        if self._last_scored is None:
            return None
        inputs, out = self._last_scored
        return {"inputs": list(inputs), "observation": out.observation, "quality": out.quality}

    def load_scores_state(self, state: dict | None) -> None:
        """Restore :meth:`scores_state`: a resumed env's first observation reuses the scores it had, bit for bit
        (the network on another batch of cells may round differently)."""
        self._last_scored = (
            None if state is None else (tuple(state["inputs"]), StateOutput(state["observation"], state["quality"]))
        )

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset, reuse_unchanged=True)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict = self._call(next_tensordict)
        if self.reward_source == "predicted":
            reward, terminated, truncated = predicted_outcome(
                self.scorer, next_tensordict.get("quality"), next_tensordict.get("truncated"), self.terminate_quality
            )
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
            shape=(*batch, self.scorer.observation_dim(proprio.shape[-1])), dtype=torch.float32, device=proprio.device
        )
        observation_spec["quality"] = Bounded(
            low=0, high=Q_MAX, shape=(*batch, 1), dtype=torch.int64, device=proprio.device
        )
        return observation_spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict)
