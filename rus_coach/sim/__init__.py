"""The MuJoCo ultrasound-scanning simulator (no RL library in it).

Parts, dm_control style: ``phantoms`` (anatomy and mechanics), ``scene`` (MJCF),
``physics`` (named accessors), ``controller`` (hybrid force-position control),
``imaging`` (B-mode images), ``ground_truth`` (image quality from geometry), ``task``
(actions, reward, termination) and ``scanner`` (a batch of cells). The envs a user
makes are in ``rus_coach.envs``.
"""

from rus_coach.sim.ground_truth import HQI, Q_MAX, ground_truth_quality, ground_truth_score
from rus_coach.sim.phantoms import PHANTOMS, Phantom, get_phantom
from rus_coach.sim.task import ACTION_LIMITS, ACTION_NAMES, NONFINITE_ACTIONS, OBSERVATION_BOUND, paper_reward

__all__ = [
    "ACTION_LIMITS",
    "ACTION_NAMES",
    "HQI",
    "NONFINITE_ACTIONS",
    "OBSERVATION_BOUND",
    "PHANTOMS",
    "Phantom",
    "Q_MAX",
    "get_phantom",
    "ground_truth_quality",
    "ground_truth_score",
    "paper_reward",
]
