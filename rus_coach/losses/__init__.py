"""TorchRL loss modules of rus_coach."""

from rus_coach.losses.coached_sac import CoachedSACLoss, normal_kl

__all__ = ["CoachedSACLoss", "normal_kl"]
