"""``CoachedSACLoss``: SAC plus a KL term towards the approximate expert policy (the paper's eq. 7).

On rows of the batch that come from the coach replay buffer (``is_coach``),
the actor is pulled towards the coach policy pi(a | s, theta_hat*):

    loss_coach_kl = kl_coef * mean_{coach rows} KL(pi_theta(. | s) || pi(. | s, theta_hat*))

Both policies are tanh-Normal with the same bounds; a shared invertible
transform leaves the KL unchanged, so it is computed exactly, in closed form,
between the two pre-tanh diagonal Normals. The coach policy is evaluated
without gradients and the critics take no part, so the term's gradient reaches
only the actor.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SACLoss

from rus_coach.losses.fused_sac import FusedSACLoss, policy_plan


def normal_kl(loc_p: torch.Tensor, scale_p: torch.Tensor, loc_q: torch.Tensor, scale_q: torch.Tensor) -> torch.Tensor:
    """KL(N(loc_p, scale_p) || N(loc_q, scale_q)) of diagonal Normals, summed over the last dimension."""
    var_ratio = (scale_p / scale_q) ** 2
    return 0.5 * (var_ratio + ((loc_p - loc_q) / scale_q) ** 2 - 1.0 - torch.log(var_ratio)).sum(-1)


class CoachedSACLoss(FusedSACLoss):
    """SAC loss with a KL pull towards a coach policy on coach-buffer samples.

    Args:
        actor_network: the SAC actor (a TorchRL probabilistic actor, tanh-Normal).
        qvalue_network: the Q network template, as for ``SACLoss``.
        coach_policy: the approximate expert policy: a probabilistic actor with the
            actor's in and out keys and distribution; held frozen here.
        kl_coef: weight lambda of the KL term (>= 0).
        **sac_kwargs: any other ``FusedSACLoss`` / ``SACLoss`` argument (``fused=False``
            runs TorchRL's SAC code for the SAC terms).

    Out keys: those of ``SACLoss`` plus ``loss_coach_kl`` (differentiable, reaches the
    actor only), ``coach_kl`` (the unweighted mean KL over coach rows, a diagnostic)
    and ``coach_fraction`` (share of coach rows in the batch, a diagnostic). Summing
    every ``loss_*`` key gives the objective.

    The batch marks coach rows with a boolean ``is_coach`` [B, 1] (renamable with
    ``set_keys(is_coach=...)``); without it, or without coach rows, ``loss_coach_kl`` is 0.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from rus_coach.losses.coached_sac import CoachedSACLoss
        >>> from rus_coach.losses.testing import tiny_actor, tiny_qvalue
        >>> actor, coach, qvalue = tiny_actor(4, 2), tiny_actor(4, 2), tiny_qvalue(4, 2)
        >>> loss = CoachedSACLoss(actor, qvalue, coach_policy=coach, kl_coef=0.5)
        >>> batch = TensorDict({
        ...     "observation": torch.randn(8, 4), "action": torch.rand(8, 2) * 2 - 1,
        ...     "is_coach": torch.arange(8).unsqueeze(-1) < 3,
        ...     ("next", "observation"): torch.randn(8, 4), ("next", "reward"): torch.randn(8, 1),
        ...     ("next", "done"): torch.zeros(8, 1, dtype=torch.bool),
        ...     ("next", "terminated"): torch.zeros(8, 1, dtype=torch.bool)}, [8])
        >>> out = loss(batch)
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_coach_kl', 'loss_qvalue']
        >>> float(out["coach_fraction"])
        0.375
    """

    @dataclass
    class _AcceptedKeys(SACLoss._AcceptedKeys):
        """SAC's keys plus ``is_coach``: the boolean key marking coach-buffer rows."""

        is_coach: NestedKey = "is_coach"

    default_keys = _AcceptedKeys

    def __init__(self, actor_network, qvalue_network, *, coach_policy, kl_coef: float = 1.0, **sac_kwargs) -> None:
        if not isinstance(kl_coef, (int, float)) or isinstance(kl_coef, bool) or kl_coef < 0:
            raise ValueError(f"kl_coef must be a number >= 0, got {kl_coef!r}")
        if not hasattr(coach_policy, "get_dist"):
            raise TypeError("coach_policy must be a TorchRL probabilistic actor (with get_dist)")
        if list(coach_policy.in_keys) != list(actor_network.in_keys) or \
                list(coach_policy.out_keys) != list(actor_network.out_keys):
            raise ValueError(f"coach_policy keys (in {coach_policy.in_keys}, out {coach_policy.out_keys}) must match "
                             f"the actor's (in {actor_network.in_keys}, out {actor_network.out_keys})")
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        self.kl_coef = float(kl_coef)
        self.coach_policy = coach_policy.requires_grad_(False)
        self._policy = None  # pi_theta(. | s) of the current batch, shared by the actor term and the KL
        if self.fused:
            self._coach = policy_plan(coach_policy, "coach policy")
            # the coach's own parameter tensors (refitted in place), read without its TensorDict modules
            self._coach_params = TensorDict.from_module(coach_policy)

    @property
    def out_keys(self):
        if self._out_keys is None:
            self._out_keys = list(super().out_keys) + ["loss_coach_kl", "coach_kl", "coach_fraction"]
        return self._out_keys

    @out_keys.setter
    def out_keys(self, values):
        self._out_keys = values

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        if not self.fused:
            return super().actor_loss(tensordict)
        self._policy = self.policy_loc_scale(tensordict.get(self._actor_key))  # the KL reuses it (same rows)
        return self._actor_loss_with(tensordict, self._policy)

    def coach_kl(self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor] | None = None
                 ) -> torch.Tensor:
        """KL(pi_theta || pi_coach) per row [B], differentiable w.r.t. the actor's parameters only.

        ``policy``: (loc, scale) of pi_theta(. | s) on these rows if already computed.
        """
        if self.fused and self._actor.plain_tanh_normal and self._coach.plain_tanh_normal:
            loc, scale = self.policy_loc_scale(tensordict.get(self._actor_key)) if policy is None else policy
            with torch.no_grad():
                coach_loc, coach_scale = self._coach.loc_scale(tensordict.get(self._coach.key), self._coach_params)
            return normal_kl(loc, scale, coach_loc, coach_scale)
        if self.fused:
            actor_dist = self._actor.distribution(
                *(self.policy_loc_scale(tensordict.get(self._actor_key)) if policy is None else policy))
        else:
            with set_exploration_type(ExplorationType.RANDOM), \
                    self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
                actor_dist = self.actor_network.get_dist(tensordict)
        with torch.no_grad():
            coach_dist = self.coach_policy.get_dist(tensordict)
        p, q = actor_dist.root_dist, coach_dist.root_dist
        return normal_kl(p.loc, p.scale, q.loc, q.scale)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        out = super().forward(tensordict)
        policy, self._policy = self._policy, None
        batch = tensordict.batch_size
        is_coach = tensordict.get(self.tensor_keys.is_coach, None)
        mask = torch.zeros(batch, dtype=torch.bool) if is_coach is None else is_coach.reshape(batch).bool()
        n_coach = mask.sum()
        if n_coach > 0:
            kl = self.coach_kl(tensordict, policy)
            mean_kl = (kl * mask).sum() / n_coach
        else:
            mean_kl = torch.zeros((), device=out["loss_actor"].device)
        extra = TensorDict({"loss_coach_kl": self.kl_coef * mean_kl, "coach_kl": mean_kl.detach(),
                            "coach_fraction": n_coach.float() / max(mask.numel(), 1)}, batch_size=out.batch_size)
        return out.update(extra)
