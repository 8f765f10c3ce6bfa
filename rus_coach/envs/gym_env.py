"""Gymnasium interface to the same scanning code (``RUSCoach-P0-v0``, ``RUSCoach-P1-v0``).

For Stable-Baselines3 and other Gymnasium users: one cell, NumPy observations,
the ground-truth quality, measurements and the B-mode image in ``info``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from rus_coach.envs.episodes import ScanningEpisodes
from rus_coach.envs.ultrasound_env import make_config

GYM_IDS = {"p0": "RUSCoach-P0-v0", "p1": "RUSCoach-P1-v0"}


class UltrasoundScanGymEnv(gym.Env):
    """Single-cell scanning env; ``make_env``'s options (``action_mode``, ``eta``, ...) apply."""

    metadata = {"render_modes": []}

    def __init__(self, phantom: str = "p0", seed: int = 0, **overrides) -> None:
        self.config = make_config(phantom, batch_size=1, seed=seed, **overrides)
        self.episodes = ScanningEpisodes(self.config)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

    @staticmethod
    def _info(values: dict) -> dict:
        return {
            "quality_gt": int(values["quality_gt"][0]),
            "force": float(values["force"][0]),
            "probe_pose": values["probe_pose"][0].copy(),
            "target_pose": values["target_pose"][0].copy(),
            "safety_violation": bool(values["safety_violation"][0]),
            **({"image": values["image"][0]} if "image" in values else {}),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.episodes.seed(seed)
        values = self.episodes.reset()
        return values["observation"][0].astype(np.float32), self._info(values)

    def step(self, action):
        values = self.episodes.step(np.asarray(action, float).reshape(1, 6))
        return (values["observation"][0].astype(np.float32), float(values["reward"][0]),
                bool(values["terminated"][0]), bool(values["truncated"][0]), self._info(values))


def register_gym_envs() -> None:
    """Register ``RUSCoach-P0-v0`` and ``RUSCoach-P1-v0`` with Gymnasium (idempotent)."""
    for phantom, env_id in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="rus_coach.envs.gym_env:UltrasoundScanGymEnv",
                         kwargs={"phantom": phantom})


register_gym_envs()
