"""``CoachedSACLoss``: SAC plus a KL term towards the approximate expert policy (the paper's eq. 7).

The sum of two loss modules on one actor: ``FusedSACLoss`` (SAC's terms, by direct
tensor operations where the networks allow it, TorchRL's ``SACLoss`` code
otherwise) and ``PolicyKLLoss`` (the KL pull on coach rows):

    loss_coach_kl = kl_coef * mean_{coach rows} KL(pi_theta(. | s) || pi(. | s, theta_hat*))

Where the actor term is computed directly, the KL reuses its pi_theta(. | s) (one
actor pass for both terms). The KL's gradient reaches only the actor.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.objectives import SACLoss

from rus_coach.losses.fused_sac import FusedSACLoss
from rus_coach.losses.policy_kl import PolicyKLLoss, normal_kl

__all__ = ["CoachedSACLoss", "normal_kl"]


class CoachedSACLoss(FusedSACLoss):
    """SAC loss with a KL pull towards a coach policy on coach-buffer samples.

    Args:
        actor_network: the SAC actor (a TorchRL probabilistic actor, tanh-Normal).
        qvalue_network: the Q network template, as for ``SACLoss``.
        coach_policy: the approximate expert policy: a probabilistic actor with the
            actor's in and out keys and distribution; held frozen here.
        kl_coef: weight lambda of the KL term (>= 0).
        **sac_kwargs: any other ``FusedSACLoss`` / ``SACLoss`` argument (``fused=False``
            runs TorchRL's SAC code for the SAC terms; ``reduction`` applies to both).

    Out keys: those of ``SACLoss`` plus ``PolicyKLLoss``'s: ``loss_coach_kl``
    (differentiable, reaches the actor only), ``coach_kl`` (the unweighted mean KL over coach
    rows, a diagnostic) and ``coach_fraction`` (share of coach rows in the batch, a
    diagnostic). Summing every ``loss_*`` key gives the objective.

    The batch marks coach rows with a boolean ``is_coach`` [B, 1] (renamable with
    ``set_keys(is_coach=...)``); without it, or without coach rows, ``loss_coach_kl`` is 0.

    Examples:
        >>> from rus_coach.losses.coached_sac import CoachedSACLoss
        >>> from rus_coach.losses.testing import tiny_actor, tiny_batch, tiny_qvalue
        >>> actor, coach, qvalue = tiny_actor(4, 2), tiny_actor(4, 2), tiny_qvalue(4, 2)
        >>> loss = CoachedSACLoss(actor, qvalue, coach_policy=coach, kl_coef=0.5)
        >>> batch = tiny_batch(8, 4, 2, coach_rows=3)
        >>> out = loss(batch)
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_coach_kl', 'loss_qvalue']
        >>> float(out["coach_fraction"])
        0.375
    """

    @dataclass
    class _AcceptedKeys(SACLoss._AcceptedKeys):
        """SAC's keys plus ``is_coach`` (the boolean key marking coach-buffer rows) and the optional ``coach_loc``
        and ``coach_scale`` (the coach policy's pre-tanh Normal on the rows, computed beforehand: ``PolicyKLLoss``)."""

        is_coach: NestedKey = "is_coach"
        coach_loc: NestedKey = "coach_loc"
        coach_scale: NestedKey = "coach_scale"

    default_keys = _AcceptedKeys

    def __init__(self, actor_network, qvalue_network, *, coach_policy, kl_coef: float = 1.0, **sac_kwargs) -> None:
        policy_kl = PolicyKLLoss(actor_network, coach_policy, kl_coef=kl_coef, reduction=sac_kwargs.get("reduction"))
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        self.coach_policy = policy_kl.coach_policy  # its weights in this loss's state dict, as they always were
        # kept out of the module tree: it holds the actor's and the coach's own tensors, already registered here
        self.__dict__["policy_kl"] = policy_kl
        self._set_in_keys()

    @property
    def kl_coef(self) -> float:
        """Weight lambda of the KL term."""
        return self.policy_kl.kl_coef

    def _set_in_keys(self) -> None:
        super()._set_in_keys()
        if "policy_kl" in self.__dict__:
            self._in_keys = list(dict.fromkeys([*self._in_keys, self.tensor_keys.is_coach]))

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        if "policy_kl" in self.__dict__:
            keys = {k: kwargs[k] for k in ("is_coach", "coach_loc", "coach_scale") if k in kwargs}
            if keys:
                self.policy_kl.set_keys(**keys)
        super()._forward_value_estimator_keys(**kwargs)

    @property
    def out_keys(self):
        if self._out_keys is None:
            self._out_keys = list(super().out_keys) + self.policy_kl.out_keys
        return self._out_keys

    @out_keys.setter
    def out_keys(self, values):
        self._out_keys = values

    def coach_kl(self, tensordict: TensorDictBase) -> torch.Tensor:
        """KL(pi_theta || pi_coach) per row [B], differentiable w.r.t. the actor's parameters only."""
        return self.policy_kl.kl(tensordict)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self._runs_fused():
            return super().forward(tensordict).update(self.policy_kl.terms(tensordict))
        if self._runs_native(tensordict):
            return self._native_forward(tensordict)
        policy, next_policy = self.policy_pair(tensordict)  # pi_theta(. | s): shared by the actor term and the KL
        return self.sac_terms(tensordict, policy, next_policy).update(self.policy_kl.terms(tensordict, policy))

    direct_gradients = True  # its forward adds the KL term, which the C++ step computes (_native_forward)

    def _native_forward(self, tensordict: TensorDictBase,
                        gradients: dict[torch.Tensor, torch.Tensor] | None = None) -> TensorDictBase:
        """The SAC terms and the KL in one C++ step (``gradients``: as in ``FusedSACLoss.native_terms``)."""
        mask, marked = self.policy_kl.marked_rows(tensordict)
        coach = self.policy_kl.coach_loc_scale(tensordict) if marked > 0 else None
        out, loss_kl, kl = self.native_terms(tensordict, coach, mask.float() if coach else None, self.kl_coef,
                                             gradients=gradients)
        return out.update(self.policy_kl.terms_from(loss_kl, kl, mask, marked))
