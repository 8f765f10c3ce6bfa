"""The scanning envs a user makes: the simulator (``rus_coach.sim``) observed through the quality network.

``make_env`` builds the batched TorchRL env (``scanning``); ``gym_env`` registers the
same code with Gymnasium as ``RUSCoach-P0-v0`` and ``RUSCoach-P1-v0`` on import;
``UltrasoundScanEnv`` is the TorchRL env of the plain simulator under both.
"""

from rus_coach.envs.gym_env import GYM_IDS, UltrasoundScanGymEnv  # registers RUSCoach-P0/P1-v0
from rus_coach.envs.scanning import SECTION_FIELDS, continue_episodes, episodes_state, make_env
from rus_coach.envs.ultrasound_env import EnvConfig, UltrasoundScanEnv

__all__ = [
    "GYM_IDS",
    "SECTION_FIELDS",
    "EnvConfig",
    "UltrasoundScanEnv",
    "UltrasoundScanGymEnv",
    "continue_episodes",
    "episodes_state",
    "make_env",
]
