"""``BatchedSACLoss``: TorchRL's ``SACLoss`` with its N critics run as one batched matrix product per layer.

``SACLoss`` runs the actor and the N critics through TensorDict modules and
``torch.vmap``; at this project's sizes (256-unit MLPs, batch 256, a 2-core CPU)
that machinery costs more than the arithmetic (``benchmarks/throughput.py``).
Where the networks are plain MLPs, this subclass computes the same terms from the
same parameters with plain tensor operations, through autograd:

- the actor's MLP runs layer by layer on the loss's ``actor_network_params`` and its
  own ``NormalParamExtractor``; actions come from the actor's own distribution
  (``compute_rsample_log_prob``, as ``SACLoss`` draws them);
- the N critics (and their targets) run together, one ``baddbmm`` per layer on the
  stacked ``[N, out, in]`` weights the loss already holds.

Same draws in the same order, same ``out_keys`` and state dict as ``SACLoss``
(checkpoints are interchangeable); values and gradients agree with TorchRL's code
to float rounding (``tests/test_batched_sac_loss.py``). Other networks or settings
run TorchRL's own code: ``batched`` says which.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import NormalParamExtractor, TensorDictModule, dispatch
from tensordict.utils import NestedKey
from torch import nn
from torchrl.modules import MLP
from torchrl.objectives import SACLoss
from torchrl.objectives.sac import compute_rsample_log_prob
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value import TD0Estimator


def _mlp_plan(root: nn.Module, mlp: MLP, what: str) -> list[tuple]:
    """The MLP as ("linear" | "norm", weight key, bias key[, eps]) and ("act", module) steps, keys into the params of
    ``root``; ValueError naming the layer where it is not Linear / LayerNorm / parameter-free layers."""
    path = next(name for name, module in root.named_modules() if module is mlp)
    prefix = tuple(path.split(".")) if path else ()
    plan = []
    for index, layer in mlp.named_children():
        if isinstance(layer, nn.Linear) and layer.bias is not None:
            plan.append(("linear", prefix + (index, "weight"), prefix + (index, "bias")))
        elif (
            isinstance(layer, nn.LayerNorm)
            and len(layer.normalized_shape) == 1
            and layer.elementwise_affine
            and layer.bias is not None
        ):
            plan.append(("norm", prefix + (index, "weight"), prefix + (index, "bias"), layer.eps))
        elif not any(True for _ in layer.parameters()) and not isinstance(layer, (nn.Dropout, nn.BatchNorm1d)):
            plan.append(("act", layer))
        else:
            raise ValueError(f"the {what}'s {type(layer).__name__} layer is not batched here")
    return plan


def _run_plan(x: torch.Tensor, plan: list[tuple], params: TensorDictBase, stacked: bool) -> torch.Tensor:
    """Apply an MLP plan; ``stacked``: params are [N, ...] and ``x`` is [N, B, in] (one product per layer)."""
    for step in plan:
        if step[0] == "act":
            x = step[1](x)
        elif step[0] == "norm":
            weight, bias = params.get(step[1]), params.get(step[2])
            x = torch.nn.functional.layer_norm(x, x.shape[-1:], eps=step[3])
            x = x * weight.unsqueeze(-2) + bias.unsqueeze(-2) if stacked else x * weight + bias
        elif stacked:
            x = torch.baddbmm(params.get(step[2]).unsqueeze(-2), x, params.get(step[1]).transpose(-1, -2))
        else:
            x = torch.nn.functional.linear(x, params.get(step[1]), params.get(step[2]))
    return x


@dataclass(frozen=True)
class PolicyPlan:
    """How to evaluate an MLP policy ``ProbabilisticActor(TensorDictModule(nn.Sequential(MLP,
    NormalParamExtractor)))`` from a parameter TensorDict, without its TensorDict modules."""

    key: NestedKey
    """The policy's one input key."""
    plan: list
    """The MLP's steps (``_mlp_plan``)."""
    extractor: nn.Module
    """The ``NormalParamExtractor`` turning the MLP output into (loc, scale)."""
    head: nn.Module
    """The probabilistic module holding the distribution class and its kwargs."""

    def loc_scale(self, observation: torch.Tensor, params: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """The distribution's (loc, scale) on ``observation`` with ``params`` (differentiable)."""
        return self.extractor(_run_plan(observation, self.plan, params, False))

    def distribution(self, loc: torch.Tensor, scale: torch.Tensor):
        """The policy's TorchRL distribution with these parameters."""
        return self.head.distribution_class(loc=loc, scale=scale, **self.head.distribution_kwargs)


def policy_plan(policy, what: str = "policy") -> PolicyPlan:
    """The :class:`PolicyPlan` of a tanh-Normal MLP policy (``rus_coach.networks.tanh_normal_actor``); ValueError
    naming what differs for policies of another form."""
    head = policy.module[0] if isinstance(getattr(policy, "module", None), nn.ModuleList) else None
    body = head.module if isinstance(head, TensorDictModule) else None
    if not (
        isinstance(body, nn.Sequential)
        and len(body) == 2
        and isinstance(body[0], MLP)
        and isinstance(body[1], NormalParamExtractor)
        and len(head.in_keys) == 1
    ):
        raise ValueError(
            f"the {what} is not ProbabilisticActor(TensorDictModule(nn.Sequential(MLP, "
            "NormalParamExtractor), one in_key))"
        )
    return PolicyPlan(head.in_keys[0], _mlp_plan(policy, body[0], what), body[1], policy.module[-1])


class BatchedSACLoss(SACLoss):
    """``SACLoss`` (v2) with the actor and critic terms computed by batched tensor operations where it can.

    Args: those of ``SACLoss``. Batched where the actor is a :func:`policy_plan` policy, the critic a
    ``ValueOperator(MLP)`` over (state keys..., action) of Linear / LayerNorm / parameter-free layers, with
    no value network (SAC v2), the TD(0) estimator, mean reduction, no alpha bounds, no ``skip_done_states``
    and no priority weights in the batch; otherwise (checked per call) ``SACLoss.forward`` runs.

    Out keys: those of ``SACLoss``: ``loss_actor``, ``loss_qvalue``, ``loss_alpha`` (differentiable) and the
    diagnostics ``alpha`` and ``entropy``.

    Attributes:
        batched: whether the networks and settings allow the batched terms (the value estimator and the
            batch's keys are checked at each call).

    Examples:
        >>> from rus_coach.losses.batched_sac import BatchedSACLoss
        >>> from rus_coach.testing import tiny_actor, tiny_batch, tiny_qvalue
        >>> loss = BatchedSACLoss(tiny_actor(4, 2), tiny_qvalue(4, 2))
        >>> loss.make_value_estimator(gamma=0.99)
        >>> batch = tiny_batch(8, 4, 2)
        >>> sorted(k for k in loss(batch).keys() if k.startswith("loss_")), loss.batched
        (['loss_actor', 'loss_alpha', 'loss_qvalue'], True)
    """

    def __init__(self, actor_network, qvalue_network, **sac_kwargs) -> None:
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        try:
            self.actor_plan = policy_plan(self.actor_network, "actor")
            qvalue = self.qvalue_network
            if not isinstance(getattr(qvalue, "module", None), MLP):
                raise ValueError("the critic is not a ValueOperator(MLP)")
            self.q_keys = list(qvalue.in_keys)
            if len(self.q_keys) < 2 or self.q_keys[-1] != self.tensor_keys.action:
                raise ValueError(f"the critic's in_keys {self.q_keys} do not end with the action after the state")
            self.q_plan = _mlp_plan(qvalue, qvalue.module, "critic")
            if self.q_plan[0][0] != "linear":
                raise ValueError("the critic does not start with a Linear layer")
            self.batched = (
                self.value_network_params is None
                and not self.skip_done_states
                and self.reduction == "mean"
                and self.min_log_alpha is None
                and self.max_log_alpha is None
            )
        except ValueError:
            self.batched = False  # networks of another form: TorchRL's code

    def runs_batched(self, tensordict: TensorDictBase) -> bool:
        """Whether this call computes the batched terms."""
        weights = tensordict.get(self.tensor_keys.priority_weight, None)
        return (
            self.batched
            and isinstance(self.value_estimator, TD0Estimator)
            and (weights is None or self.use_prioritized_weights not in (True, "auto"))
        )

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self.runs_batched(tensordict):
            return super().forward(tensordict)
        return self.sac_terms(tensordict, self.policy_loc_scale(tensordict.get(self.actor_plan.key)))

    def policy_loc_scale(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(loc, scale) of pi_theta(. | s) with the loss's live actor parameters (differentiable)."""
        return self.actor_plan.loc_scale(observation, self.actor_network_params)

    def draw(self, loc: torch.Tensor, scale: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action and its log-probability, drawn as ``SACLoss`` draws them."""
        return compute_rsample_log_prob(self.actor_plan.distribution(loc, scale))

    def qvalues(
        self,
        tensordict: TensorDictBase,
        action: torch.Tensor,
        params: TensorDictBase,
        state_product: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Q_i(s, a) of the N critics with ``params`` (stacked [N, ...]), [N, B], and the first layer's product with
        the state's columns plus its bias, [N, B, H]: W [s, a] + b = (W_s s + b) + W_a a. A second call on the same
        states with another action passes that product back as ``state_product`` (the state is multiplied once)."""
        n, width = self.num_qvalue_nets, action.shape[-1]
        weight = params.get(self.q_plan[0][1])
        if state_product is None:
            state = torch.cat([tensordict.get(key) for key in self.q_keys[:-1]], -1)
            state_product = torch.baddbmm(
                params.get(self.q_plan[0][2]).unsqueeze(-2),
                state.expand(n, *state.shape),
                weight[..., :-width].transpose(-1, -2),
            )
        x = torch.baddbmm(state_product, action.expand(n, *action.shape), weight[..., -width:].transpose(-1, -2))
        return _run_plan(x, self.q_plan[1:], params, True).squeeze(-1), state_product

    def td_target(self, tensordict: TensorDictBase) -> torch.Tensor:
        """SAC v2's TD(0) target r + gamma (1 - terminated) (min_i Q'_i(s', a') - alpha log pi(a' | s')) [B], with
        a' ~ pi(. | s') drawn here (no gradient)."""
        keys = self.value_estimator.tensor_keys
        with torch.no_grad():
            next_td = tensordict.get("next")
            next_action, next_log_prob = self.draw(*self.policy_loc_scale(next_td.get(self.actor_plan.key)))
            next_q = self.qvalues(next_td, next_action, self.target_qvalue_network_params)[0]
            next_value = (next_q - self.log_alpha.exp() * next_log_prob).min(0)[0]
            terminated = next_td.get(keys.terminated, None)
            terminated = next_td.get(keys.done) if terminated is None else terminated
            return (
                next_td.get(keys.reward).squeeze(-1)
                + self.value_estimator.gamma * (~terminated.squeeze(-1)).int() * next_value
            )

    def sac_terms(self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor]) -> TensorDictBase:
        """``SACLoss.forward``'s out keys, with (loc, scale) of pi_theta(. | s) given (another term may share them).

        Draws as ``SACLoss``: the target's next action a' first, then the actor term's a~.
        """
        alpha = self.log_alpha.detach().exp()
        target = self.td_target(tensordict)
        q, state_product = self.qvalues(tensordict, tensordict.get(self.tensor_keys.action), self.qvalue_network_params)
        loss_qvalue = distance_loss(q, target.expand_as(q), loss_function=self.loss_function).sum(0).mean()
        tensordict.set(self.tensor_keys.priority, (q - target).abs().detach().max(0)[0])
        action, log_prob = self.draw(*policy)
        # the critics' parameters detached (their state product too): the actor term moves the actor only
        min_q = self.qvalues(tensordict, action, self.qvalue_network_params.detach(), state_product.detach())[0]
        min_q = min_q.min(0)[0]
        return TensorDict(
            {
                "loss_actor": (alpha * log_prob - min_q).mean(),
                "loss_qvalue": loss_qvalue,
                "loss_alpha": self.alpha_loss(log_prob.detach()).mean(),
                "alpha": alpha,
                "entropy": -log_prob.detach().mean(),
            },
            batch_size=[],
        )
