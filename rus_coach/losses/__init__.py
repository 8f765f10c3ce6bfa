"""TorchRL loss modules of rus_coach."""

from rus_coach.losses.coached_sac import CoachedSACLoss, normal_kl
from rus_coach.losses.fused_sac import FusedSACLoss

__all__ = ["CoachedSACLoss", "FusedSACLoss", "normal_kl"]
