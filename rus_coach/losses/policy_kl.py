"""``PolicyKLLoss``: the KL pull of an actor towards a coach policy on marked rows (the paper's eq. 7 term).

    loss_coach_kl = kl_coef * mean_{rows with is_coach} KL(pi_theta(. | s) || pi(. | s, theta_hat*))

A loss module of its own, so that it composes with any TorchRL loss on the
same actor: sum its ``loss_*`` with those of ``SACLoss``, ``BatchedSACLoss``, TD3+BC...
(``CoachedSACLoss`` is that sum for SAC). Both policies are tanh-Normal with the
same bounds; a shared invertible transform leaves the KL unchanged, so it is
computed exactly, in closed form, between the two pre-tanh diagonal Normals. The
coach policy is evaluated without gradients and no critic takes part: the term's
gradient reaches only the actor.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule, dispatch
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import LossModule

REDUCTIONS = ("mean", "sum", "none")


def normal_kl(loc_p: torch.Tensor, scale_p: torch.Tensor, loc_q: torch.Tensor, scale_q: torch.Tensor) -> torch.Tensor:
    """KL(N(loc_p, scale_p) || N(loc_q, scale_q)) of diagonal Normals, summed over the last dimension."""
    var_ratio = (scale_p / scale_q) ** 2
    return 0.5 * (var_ratio + ((loc_p - loc_q) / scale_q) ** 2 - 1.0 - torch.log(var_ratio)).sum(-1)


class PolicyKLLoss(LossModule):
    """KL(pi_theta || pi_coach) on the rows a boolean mask marks, as a TorchRL loss.

    Args:
        actor_network: the actor pi_theta (a TorchRL probabilistic actor, tanh-Normal); its
            parameters are the module's own, so the term's gradient lands where another loss on
            the same actor (and its optimiser) has them.
        coach_policy: the coach's policy pi(a | s, theta_hat*): a probabilistic actor with the
            actor's in and out keys and distribution; held frozen here (refit it in place).
        kl_coef: weight lambda of the term (>= 0).
        reduction: 'mean' (default: the mean over marked rows, 0 without any), 'sum' (over marked
            rows) or 'none' (per row, 0 on unmarked rows).

    Keys (``set_keys``): ``is_coach``, the boolean [B, 1] mask of the rows the pull applies to
    (coach-buffer rows); a batch without it has none. ``coach_loc`` and ``coach_scale``, optional: the
    coach policy's pre-tanh (loc, scale) [B, A] on the batch's rows, where they were computed beforehand
    (the coach policy is fixed between refits: ``CoachingProgram`` keeps them per row of R^c); a batch
    without them has the coach policy evaluated on it.

    Out keys: ``loss_coach_kl`` (differentiable, reaches the actor only); the diagnostics
    ``coach_kl`` (the unweighted KL: mean over marked rows, or per row with 'none') and
    ``coach_fraction`` (the share of marked rows; with 'none' the mask as 0/1 per row).

    Examples:
        >>> from torchrl.objectives import SACLoss
        >>> from rus_coach.losses.policy_kl import PolicyKLLoss
        >>> from rus_coach.testing import tiny_actor, tiny_batch, tiny_qvalue
        >>> actor, coach = tiny_actor(4, 2), tiny_actor(4, 2)
        >>> sac, kl = SACLoss(actor, tiny_qvalue(4, 2)), PolicyKLLoss(actor, coach, kl_coef=0.5)
        >>> batch = tiny_batch(8, 4, 2, coach_rows=3)
        >>> out = sac(batch).update(kl(batch))
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_coach_kl', 'loss_qvalue']
        >>> float(out["coach_fraction"])
        0.375
    """

    @dataclass
    class _AcceptedKeys:
        """Keys this loss reads.

        Attributes:
            is_coach: the boolean [B, 1] mask of the rows the KL applies to.
            coach_loc: the coach policy's pre-tanh loc [B, A] on these rows, if computed beforehand.
            coach_scale: its pre-tanh scale [B, A], with ``coach_loc``.
        """

        is_coach: NestedKey = "is_coach"
        coach_loc: NestedKey = "coach_loc"
        coach_scale: NestedKey = "coach_scale"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams

    def __init__(self, actor_network, coach_policy, *, kl_coef: float = 1.0, reduction: str | None = None) -> None:
        if not isinstance(kl_coef, (int, float)) or isinstance(kl_coef, bool) or kl_coef < 0:
            raise ValueError(f"kl_coef must be a number >= 0, got {kl_coef!r}")
        if reduction is None:
            reduction = "mean"
        if reduction not in REDUCTIONS:
            raise ValueError(f"reduction={reduction!r}: expected one of {', '.join(REDUCTIONS)}")
        if not hasattr(coach_policy, "get_dist"):
            raise TypeError("coach_policy must be a TorchRL probabilistic actor (with get_dist)")
        if list(coach_policy.in_keys) != list(actor_network.in_keys) or list(coach_policy.out_keys) != list(
            actor_network.out_keys
        ):
            raise ValueError(
                f"coach_policy keys (in {coach_policy.in_keys}, out {coach_policy.out_keys}) must match "
                f"the actor's (in {actor_network.in_keys}, out {actor_network.out_keys})"
            )
        super().__init__()
        self.convert_to_functional(actor_network, "actor_network")
        self.coach_policy = coach_policy.requires_grad_(False)
        self.kl_coef = float(kl_coef)
        self.reduction = reduction

    @property
    def in_keys(self) -> list[NestedKey]:
        return [*self.actor_network.in_keys, self.tensor_keys.is_coach]

    @property
    def out_keys(self) -> list[str]:
        return ["loss_coach_kl", "coach_kl", "coach_fraction"]

    def kl(self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """KL(pi_theta || pi_coach) per row [B], differentiable w.r.t. the actor's parameters only.

        ``policy``: (loc, scale) of pi_theta's pre-tanh Normal on these rows, when another term already
        computed it (``CoachedSACLoss`` shares its actor term's).
        """
        if policy is None:
            with (
                set_exploration_type(ExplorationType.RANDOM),
                self.actor_network_params.to_module(self.actor_network, preserve_module_state=False),
            ):
                actor = self.actor_network.get_dist(tensordict).root_dist
            policy = actor.loc, actor.scale
        return self.divergence(*policy, *self.coach_loc_scale(tensordict))

    def divergence(
        self, loc: torch.Tensor, scale: torch.Tensor, coach_loc: torch.Tensor, coach_scale: torch.Tensor
    ) -> torch.Tensor:
        """Eq. (7)'s divergence per row [B] between pi_theta's and the coach's pre-tanh Normals: KL(pi_theta ||
        pi_coach) in closed form (override it to pull by another divergence; every caller of the KL reads it)."""
        return normal_kl(loc, scale, coach_loc, coach_scale)

    def coach_loc_scale(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """(loc, scale) of the coach policy's pre-tanh Normal on these rows (no gradient): the batch's own
        ``coach_loc`` and ``coach_scale`` where it carries them, else the coach policy evaluated on it."""
        loc = tensordict.get(self.tensor_keys.coach_loc, None)
        if loc is not None:
            return loc, tensordict.get(self.tensor_keys.coach_scale)
        with torch.no_grad():
            root = self.coach_policy.get_dist(tensordict).root_dist
            return root.loc, root.scale

    def marked_rows(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """The boolean mask [B] of the rows the pull applies to, and their count."""
        batch = tensordict.batch_size
        is_coach = tensordict.get(self.tensor_keys.is_coach, None)
        mask = torch.zeros(batch, dtype=torch.bool) if is_coach is None else is_coach.reshape(batch).bool()
        return mask, mask.sum()

    def terms(
        self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> TensorDictBase:
        """The out keys on ``tensordict`` (``policy`` as in :meth:`kl`)."""
        batch = tensordict.batch_size
        mask, n_marked = self.marked_rows(tensordict)
        if self.reduction == "none":
            kl = (
                torch.where(mask, self.kl(tensordict, policy), 0.0)
                if n_marked > 0
                else torch.zeros(batch, device=mask.device)
            )
            return TensorDict(
                {"loss_coach_kl": self.kl_coef * kl, "coach_kl": kl.detach(), "coach_fraction": mask.float()},
                batch_size=batch,
            )
        if n_marked == 0:  # no KL evaluation (nor coach-policy pass) on batches without marked rows
            kl = torch.zeros((), device=mask.device)
        else:
            kl = (self.kl(tensordict, policy) * mask).sum() / (n_marked if self.reduction == "mean" else 1)
        return TensorDict(
            {
                "loss_coach_kl": self.kl_coef * kl,
                "coach_kl": kl.detach(),
                "coach_fraction": n_marked.float() / max(mask.numel(), 1),
            },
            batch_size=[],
        )

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.terms(tensordict)
