"""TorchRL loss modules of rus_coach and the SAC assembly that uses them."""

from rus_coach.losses.batched_sac import BatchedSACLoss
from rus_coach.losses.coach_bc import CoachBCLoss
from rus_coach.losses.coached_sac import CoachedSACLoss
from rus_coach.losses.policy_kl import PolicyKLLoss, normal_kl

__all__ = ["BatchedSACLoss", "CoachBCLoss", "CoachedSACLoss", "PolicyKLLoss", "normal_kl"]
