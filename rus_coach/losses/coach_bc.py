"""``CoachBCLoss``: behaviour cloning of the coach's actions on marked rows (a recipe's term, not the paper's).

    loss_coach_bc = bc_coef * mean_{rows with is_coach} -log pi_theta(a^c | s)

The BC regulariser of TD3+BC (Fujimoto & Gu 2021) and of IWR-style learning from
interventions, here on the coach-buffer rows only: where the KL of eq. (7) pulls the
actor towards pi_hat, a model of the coach fitted on R^c, this term pulls it towards
the coach's own actions. A loss module of its own, composed with SAC by
``CoachedSACLoss(bc_coef=...)``; its gradient reaches only the actor.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule, dispatch
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import LossModule


class CoachBCLoss(LossModule):
    """-log pi_theta(a | s) on the rows a boolean mask marks, as a TorchRL loss.

    Args:
        actor_network: the actor pi_theta (a TorchRL probabilistic actor with a bounded distribution, e.g.
            tanh-Normal); its parameters are the module's own, as in ``PolicyKLLoss``.
        bc_coef: weight of the term (> 0).
        action_edge: the marked rows' actions are clamped to +-edge before their log-density is taken (a
            tanh-Normal's density is infinite at +-1; the coach's actions reach the bounds).

    Keys (``set_keys``): ``is_coach``, the boolean [B, 1] mask of the rows to clone (coach-buffer rows; a batch
    without it has none), and ``action``, their actions.

    Out keys: ``loss_coach_bc`` (differentiable, reaches the actor only; 0 without marked rows) and the
    diagnostic ``coach_bc_nll`` (the unweighted mean negative log-likelihood over marked rows).

    Examples:
        >>> from rus_coach.losses.coach_bc import CoachBCLoss
        >>> from rus_coach.testing import tiny_actor, tiny_batch
        >>> bc = CoachBCLoss(tiny_actor(4, 2), bc_coef=0.5)
        >>> out = bc(tiny_batch(8, 4, 2, coach_rows=3))
        >>> sorted(out.keys())
        ['coach_bc_nll', 'loss_coach_bc']
    """

    @dataclass
    class _AcceptedKeys:
        """Keys this loss reads.

        Attributes:
            is_coach: the boolean [B, 1] mask of the rows to clone.
            action: the actions of the rows.
        """

        is_coach: NestedKey = "is_coach"
        action: NestedKey = "action"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams

    def __init__(self, actor_network, *, bc_coef: float, action_edge: float = 0.999) -> None:
        if not isinstance(bc_coef, (int, float)) or isinstance(bc_coef, bool) or not bc_coef > 0:
            raise ValueError(f"bc_coef must be a number > 0, got {bc_coef!r}")
        if not isinstance(action_edge, (int, float)) or not 0 < action_edge < 1:
            raise ValueError(f"action_edge must be a number in (0, 1), got {action_edge!r}")
        if not hasattr(actor_network, "get_dist"):
            raise TypeError("actor_network must be a TorchRL probabilistic actor (with get_dist)")
        super().__init__()
        self.convert_to_functional(actor_network, "actor_network")
        self.bc_coef = float(bc_coef)
        self.action_edge = float(action_edge)

    @property
    def in_keys(self) -> list[NestedKey]:
        return [*self.actor_network.in_keys, self.tensor_keys.action, self.tensor_keys.is_coach]

    @property
    def out_keys(self) -> list[str]:
        return ["loss_coach_bc", "coach_bc_nll"]

    def nll(self, tensordict: TensorDictBase) -> torch.Tensor:
        """-log pi_theta(a | s) per row [B] (actions clamped to +-``action_edge``), differentiable w.r.t. the
        actor's parameters."""
        with (
            set_exploration_type(ExplorationType.RANDOM),
            self.actor_network_params.to_module(self.actor_network, preserve_module_state=False),
        ):
            dist = self.actor_network.get_dist(tensordict)
        action = tensordict.get(self.tensor_keys.action).clamp(-self.action_edge, self.action_edge)
        return -dist.log_prob(action).reshape(tensordict.batch_size)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch = tensordict.batch_size
        is_coach = tensordict.get(self.tensor_keys.is_coach, None)
        mask = torch.zeros(batch, dtype=torch.bool) if is_coach is None else is_coach.reshape(batch).bool()
        n_marked = mask.sum()
        if n_marked == 0:  # no actor pass on batches without coach rows
            nll = torch.zeros((), device=mask.device)
        else:
            rows = tensordict[mask]
            nll = self.nll(rows).mean()
        return TensorDict({"loss_coach_bc": self.bc_coef * nll, "coach_bc_nll": nll.detach()}, batch_size=[])
