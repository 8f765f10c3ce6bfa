"""TorchRL loss modules of rus_coach."""

from rus_coach.losses.coached_sac import CoachedSACLoss
from rus_coach.losses.policy_kl import PolicyKLLoss, normal_kl
from rus_coach.losses.fused_sac import FusedSACLoss

__all__ = ["CoachedSACLoss", "FusedSACLoss", "PolicyKLLoss", "normal_kl"]
