"""MuJoCo ultrasound-scanning simulator.

Parts, dm_control style: ``phantoms`` (anatomy and mechanics), ``scene`` (MJCF),
``physics`` (named accessors), ``controller`` (hybrid force-position control),
``ground_truth`` (image quality from geometry), ``task`` (actions, reward,
termination), ``scanner`` (a batch of cells) and ``ultrasound_env`` (the TorchRL
env); ``gym_env`` registers the same code with Gymnasium.
"""

from rus_coach.envs.ground_truth import HQI, Q_MAX, ground_truth_quality, ground_truth_score
from rus_coach.envs.phantoms import PHANTOMS, Phantom, get_phantom
from rus_coach.envs.task import ACTION_LIMITS, ACTION_NAMES, paper_reward
from rus_coach.envs.ultrasound_env import EnvConfig, UltrasoundScanEnv, make_env
from rus_coach.envs.gym_env import GYM_IDS, UltrasoundScanGymEnv  # registers RUSCoach-P0/P1-v0

__all__ = [
    "ACTION_LIMITS", "ACTION_NAMES", "EnvConfig", "GYM_IDS", "HQI", "UltrasoundScanGymEnv", "PHANTOMS", "Phantom", "Q_MAX", "UltrasoundScanEnv",
    "get_phantom", "ground_truth_quality", "ground_truth_score", "make_env", "paper_reward",
]
