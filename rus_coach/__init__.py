"""rus_coach: coaching a robotic sonographer with sparse expert feedback.

Implements, in simulation, Raina, Balakuntala et al., "Coaching a Robotic
Sonographer: Learning Robotic Ultrasound with Sparse Expert's Feedback".

Subpackages and entry points:
    rus_coach.sim       MuJoCo scanning simulator (physics, control, imaging, task, TorchRL env)
    rus_coach.quality    image-quality network: the RL state and reward
    rus_coach.coaching   synthetic coach, trajectory correction, reward model, expert policy
    rus_coach.losses     TorchRL loss modules (BatchedSACLoss, PolicyKLLoss, CoachedSACLoss) and the SAC assembly
    python -m rus_coach.train / rus_coach.evaluate / rus_coach.demo
"""

from rus_coach.runtime import rendering as _rendering  # noqa: F401  (first: MuJoCo reads its GL backend once, at import)

__version__ = "0.1.0"
