"""``CoachedSACLoss``: SAC plus a KL term towards the approximate expert policy (the paper's eq. 7).

The sum of two loss modules on one actor: ``BatchedSACLoss`` (TorchRL's ``SACLoss``,
its critics batched where the networks allow it) and ``PolicyKLLoss`` (the KL pull
on coach rows):

    loss_coach_kl = kl_coef * mean_{coach rows} KL(pi_theta(. | s) || pi(. | s, theta_hat*))

Where the SAC terms are batched, the KL reuses their pi_theta(. | s) (one actor
pass for both terms). The KL's gradient reaches only the actor. With ``bc_coef`` > 0
a third module joins the sum: ``CoachBCLoss``, behaviour cloning of the coach rows'
actions (a recipe's term, ``coaching.update.bc_coef``).
"""

from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.objectives import SACLoss

from rus_coach.losses.batched_sac import BatchedSACLoss
from rus_coach.losses.coach_bc import CoachBCLoss
from rus_coach.losses.policy_kl import PolicyKLLoss

__all__ = ["CoachedSACLoss"]


class CoachedSACLoss(BatchedSACLoss):
    """SAC loss with a KL pull towards a coach policy on coach-buffer samples.

    Args:
        actor_network: the SAC actor (a TorchRL probabilistic actor, tanh-Normal).
        qvalue_network: the Q network template, as for ``SACLoss``.
        coach_policy: the approximate expert policy: a probabilistic actor with the
            actor's in and out keys and distribution; held frozen here.
        kl_coef: weight lambda of the KL term (>= 0).
        policy_kl_class: the KL term's class, ``PolicyKLLoss`` or a subclass (one that overrides
            ``divergence`` pulls by another divergence).
        bc_coef: weight of ``CoachBCLoss`` on the coach rows (0, the default: no such term).
        **sac_kwargs: any other ``SACLoss`` argument (``reduction`` applies to both).

    Out keys: those of ``SACLoss`` plus ``PolicyKLLoss``'s: ``loss_coach_kl``
    (differentiable, reaches the actor only), ``coach_kl`` (the unweighted mean KL over coach
    rows, a diagnostic) and ``coach_fraction`` (share of coach rows in the batch, a
    diagnostic); with ``bc_coef`` > 0, ``CoachBCLoss``'s ``loss_coach_bc`` and ``coach_bc_nll``. Summing every
    ``loss_*`` key gives the objective.

    The batch marks coach rows with a boolean ``is_coach`` [B, 1] (renamable with
    ``set_keys(is_coach=...)``); without it, or without coach rows, ``loss_coach_kl`` is 0.

    Examples:
        >>> from rus_coach.losses.coached_sac import CoachedSACLoss
        >>> from rus_coach.testing import tiny_actor, tiny_batch, tiny_qvalue
        >>> actor, coach, qvalue = tiny_actor(4, 2), tiny_actor(4, 2), tiny_qvalue(4, 2)
        >>> loss = CoachedSACLoss(actor, qvalue, coach_policy=coach, kl_coef=0.5)
        >>> loss.make_value_estimator(gamma=0.99)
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

    def __init__(
        self,
        actor_network,
        qvalue_network,
        *,
        coach_policy,
        kl_coef: float = 1.0,
        policy_kl_class: type[PolicyKLLoss] = PolicyKLLoss,
        bc_coef: float = 0.0,
        **sac_kwargs,
    ) -> None:
        if not (isinstance(policy_kl_class, type) and issubclass(policy_kl_class, PolicyKLLoss)):
            raise TypeError(f"policy_kl_class must be PolicyKLLoss or a subclass, got {policy_kl_class!r}")
        policy_kl = policy_kl_class(actor_network, coach_policy, kl_coef=kl_coef, reduction=sac_kwargs.get("reduction"))
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        self.coach_policy = policy_kl.coach_policy  # its weights in this loss's state dict
        # kept out of the module tree: it holds the actor's and the coach's own tensors, already registered here
        self.__dict__["policy_kl"] = policy_kl
        self.__dict__["coach_bc"] = CoachBCLoss(actor_network, bc_coef=bc_coef) if bc_coef else None

    @property
    def kl_coef(self) -> float:
        """Weight lambda of the KL term."""
        return self.policy_kl.kl_coef

    @property
    def in_keys(self) -> list[NestedKey]:
        return list(dict.fromkeys([*super().in_keys, self.tensor_keys.is_coach]))

    @property
    def out_keys(self) -> list[str]:
        return [*super().out_keys, *self.policy_kl.out_keys, *(self.coach_bc.out_keys if self.coach_bc else [])]

    def set_keys(self, **kwargs) -> None:
        """``SACLoss.set_keys``; the coach keys (``is_coach``, ``coach_loc``, ``coach_scale``) reach the KL term too."""
        super().set_keys(**kwargs)
        keys = {k: v for k, v in kwargs.items() if k in ("is_coach", "coach_loc", "coach_scale")}
        if keys and "policy_kl" in self.__dict__:
            self.policy_kl.set_keys(**keys)
            if self.coach_bc is not None and "is_coach" in keys:
                self.coach_bc.set_keys(is_coach=keys["is_coach"])

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self.runs_batched(tensordict):
            out = super().forward(tensordict).update(self.policy_kl.terms(tensordict))
        else:
            policy = self.policy_loc_scale(tensordict.get(self.actor_plan.key))  # shared by the actor term and the KL
            out = self.sac_terms(tensordict, policy).update(self.policy_kl.terms(tensordict, policy))
        return out.update(self.coach_bc(tensordict)) if self.coach_bc is not None else out
