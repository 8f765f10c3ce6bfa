"""MuJoCo ultrasound-scanning simulator.

Parts, dm_control style: ``phantoms`` (anatomy and mechanics), ``scene`` (MJCF),
``physics`` (named accessors), ``controller`` (hybrid force-position control),
``ground_truth`` (image quality from geometry), ``task`` (actions, reward,
termination), ``scanner`` (a batch of cells) and ``ultrasound_env`` (the TorchRL
env of the plain simulator). ``rus_coach.scanning`` adds the quality network on top
(``make_env``, the Gymnasium envs).
"""

from rus_coach.envs.ground_truth import HQI, Q_MAX, ground_truth_quality, ground_truth_score
from rus_coach.envs.phantoms import PHANTOMS, Phantom, get_phantom
from rus_coach.envs.task import ACTION_LIMITS, ACTION_NAMES, NONFINITE_ACTIONS, OBSERVATION_BOUND, paper_reward
from rus_coach.envs.ultrasound_env import EnvConfig, UltrasoundScanEnv

__all__ = [
    "ACTION_LIMITS", "ACTION_NAMES", "EnvConfig", "HQI", "NONFINITE_ACTIONS", "OBSERVATION_BOUND", "PHANTOMS",
    "Phantom", "Q_MAX", "UltrasoundScanEnv",
    "get_phantom", "ground_truth_quality", "ground_truth_score", "paper_reward",
]
