"""Gymnasium interface to the same scanning code (``RUSCoach-P0-v0``, ``RUSCoach-P1-v0``).

For Stable-Baselines3 and other Gymnasium users: one cell, NumPy observations,
the predicted and ground-truth quality, measurements and the B-mode image in ``info``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from rus_coach.sim.episodes import ScanningEpisodes
from rus_coach.sim.task import OBSERVATION_BOUND
from rus_coach.envs.ultrasound_env import make_config
from rus_coach.quality.state import predicted_outcome, quality_setup

GYM_IDS = {"p0": "RUSCoach-P0-v0", "p1": "RUSCoach-P1-v0"}


def observation_space(scorer) -> gym.spaces.Box:
    """The observation's true bounds: the proprioceptive part in +-OBSERVATION_BOUND (clipped there), the quality
    network's features (the output of a ReLU) in [0, inf): no finite maximum is known for them."""
    state = scorer.state if scorer else "ground_truth"
    features = 0 if state == "ground_truth" else scorer.feature_dim
    proprio = 0 if state == "quality_features" else 6
    low = np.concatenate([np.zeros(features), np.full(proprio, -OBSERVATION_BOUND)])
    high = np.concatenate([np.full(features, np.inf), np.full(proprio, OBSERVATION_BOUND)])
    return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class UltrasoundScanGymEnv(gym.Env):
    """Single-cell scanning env with ``make_env``'s options (``state``, ``reward_source``, ``action_mode``, ...).

    As in ``make_env``, the default is the paper's: quality-network features as the
    observation, eq. (2) on the predicted rating as the reward, episodes ending at
    predicted q = 5 or after 50 steps. An action is 6 finite numbers of shape (6,); a wrong shape or a NaN/inf
    is a ValueError that changes nothing (``nonfinite_actions='zero'`` zeroes NaN/inf components instead and
    ``info['action_repaired']`` says whether it did).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        phantom: str = "p0",
        seed: int = 0,
        state: str = "quality_features",
        reward_source: str = "predicted",
        quality_checkpoint: str | None = None,
        **overrides,
    ) -> None:
        config, self.scorer, self.terminate_quality = quality_setup(
            make_config(phantom, batch_size=1, seed=seed, **overrides), state, reward_source, quality_checkpoint
        )
        self.reward_source = reward_source
        self.config = config
        self.episodes = ScanningEpisodes(self.config)
        self.observation_space = observation_space(self.scorer)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

    def _observe(self, values: dict) -> tuple[np.ndarray, int | None]:
        """Observation and the predicted rating (None without a network)."""
        if self.scorer is None:
            return values["observation"][0].astype(np.float32), None
        out = self.scorer(
            torch.as_tensor(values["image"]),
            torch.as_tensor(values["force"], dtype=torch.float32),
            torch.as_tensor(values["observation"], dtype=torch.float32),
        )
        return out.observation[0].numpy().astype(np.float32), int(out.quality[0, 0])

    @staticmethod
    def _info(values: dict, quality: int | None) -> dict:
        return {
            **({"quality": quality} if quality is not None else {}),
            "quality_gt": int(values["quality_gt"][0]),
            "force": float(values["force"][0]),
            "probe_pose": values["probe_pose"][0].copy(),
            "target_pose": values["target_pose"][0].copy(),
            "safety_violation": bool(values["safety_violation"][0]),
            **({"image": values["image"][0]} if "image" in values else {}),
            **({"action_repaired": bool(values["action_repaired"][0])} if "action_repaired" in values else {}),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.episodes.seed(seed)
        values = self.episodes.reset()
        observation, quality = self._observe(values)
        return observation, self._info(values, quality)

    def step(self, action):
        values = self.episodes.step(action, self.action_space.shape)
        observation, quality = self._observe(values)
        reward, terminated = float(values["reward"][0]), bool(values["terminated"][0])
        truncated = bool(values["truncated"][0])
        if self.reward_source == "predicted":
            r, term, trunc = predicted_outcome(
                self.scorer, torch.tensor([[quality]]), torch.tensor([[truncated]]), self.terminate_quality
            )
            reward, terminated, truncated = float(r[0, 0]), bool(term[0, 0]), bool(trunc[0, 0])
        return observation, reward, terminated, truncated, self._info(values, quality)


def register_gym_envs() -> None:
    """Register ``RUSCoach-P0-v0`` and ``RUSCoach-P1-v0`` with Gymnasium (idempotent)."""
    for phantom, env_id in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="rus_coach.envs.gym_env:UltrasoundScanGymEnv", kwargs={"phantom": phantom})


register_gym_envs()
