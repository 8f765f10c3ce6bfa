"""The scanning task for RL libraries: the simulator observed through the quality network.

``make_env`` builds the batched TorchRL env (``env``); ``gym_env`` registers the
same code with Gymnasium as ``RUSCoach-P0-v0`` and ``RUSCoach-P1-v0`` on import.
"""

from rus_coach.scanning.env import SECTION_FIELDS, make_env
from rus_coach.scanning.gym_env import GYM_IDS, UltrasoundScanGymEnv  # registers RUSCoach-P0/P1-v0

__all__ = ["GYM_IDS", "SECTION_FIELDS", "UltrasoundScanGymEnv", "make_env"]
