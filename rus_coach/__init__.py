"""rus_coach: coaching a robotic sonographer with sparse expert feedback.

Implements, in simulation, Raina, Balakuntala et al., "Coaching a Robotic
Sonographer: Learning Robotic Ultrasound with Sparse Expert's Feedback".

Subpackages:
    rus_coach.envs    MuJoCo scanning simulator (physics, control, task, TorchRL env)
    rus_coach.losses  TorchRL loss modules (the coached SAC objective)
"""

__version__ = "0.1.0"
