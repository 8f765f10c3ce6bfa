"""``FusedSACLoss``: TorchRL's SAC loss with its critic ensemble run as batched matrix products.

``SACLoss`` evaluates the actor and the N critics through TensorDict modules,
``to_module`` parameter swaps and ``torch.vmap``. At this project's sizes
(256-unit MLPs, batch 256, a 2-core CPU) that machinery costs more than the
arithmetic (``benchmarks/throughput.py`` measures both; ``docs/performance.md``).
This subclass overrides only the two terms that use the networks,
``qvalue_v2_loss`` and ``actor_loss``, and computes them from the same
parameters with plain tensor operations:

- the actor's MLP runs layer by layer on the loss's ``actor_network_params``, its
  ``NormalParamExtractor`` is the actor's own, and tanh-Normal actions are drawn
  by the same operations as TorchRL's ``TanhNormal.rsample_and_log_prob``;
- the N critics (and their targets) run together, one ``baddbmm`` per layer on
  the stacked ``[N, out, in]`` weights the loss already holds;
- the TD(0) target is SAC v2's ``r + gamma (1 - terminated) (min_i Q'_i - alpha log pi)``;
- with ``hand_backward`` (the default), each MLP runs once per update over both of its row sets
  (the actor over s and s', the critics over (s, a) and (s, a~)) as one autograd node whose
  backward is written out (``rus_coach.losses.mlp_stack``): weights learn from the rows whose
  term owns them, a~ gets the actor term's gradient, nothing else goes back;
- with ``native`` (the default where it applies), those operations and the tanh-Normal draws,
  the TD target and the losses run as one compiled C++ call forward and one backward
  (``rus_coach.losses.native_sac``): no Python or autograd between them.

Same random draws in the same order, same reductions, same ``out_keys`` and
state dict as ``SACLoss`` (checkpoints are interchangeable); the values and
gradients agree with TorchRL's code to float rounding (``tests/test_fused_sac_loss.py``).
Networks of another form, or another value estimator, run TorchRL's own code
(``fused=False`` asks for it, ``fused=True`` refuses them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import NormalParamExtractor, TensorDictModule, dispatch
from tensordict.nn.utils import biased_softplus
from tensordict.utils import NestedKey
from torch import nn
from torch.nn.modules.module import _global_forward_hooks, _global_forward_pre_hooks
from torchrl.modules import MLP, TanhNormal
from torchrl.modules.distributions.utils import safetanh_noeps
from torchrl.objectives import SACLoss
from torchrl.objectives import common as torchrl_loss_common
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value import TD0Estimator

from rus_coach.losses.mlp_stack import StackLayout, activations, layer_params, mlp_stack, supports
from rus_coach.losses.native_sac import NativeSACTerms, NativeUnavailable, native_module


_TARGET_UPDATER_CHECK = getattr(torchrl_loss_common, "_updater_check_forward_prehook", None)
"""The forward pre-hook every TorchRL loss registers (it warns where the targets have no updater), run as is by
``objective_and_gradients``; a private name of the pinned TorchRL: where it is gone, any pre-hook keeps the module call."""

DISTANCES = ("l2", "smooth_l1", "l1")
"""The critic losses (``distance_loss``'s ``loss_function``) the C++ step implements, by its codes 0, 1, 2."""


def _mlp_plan(root: nn.Module, mlp: MLP, what: str) -> list:
    """The MLP as a list of ("linear", weight key, bias key) and ("act", module) steps, keys into the loss params."""
    path = next(name for name, module in root.named_modules() if module is mlp)
    prefix = tuple(path.split(".")) if path else ()
    plan = []
    for index, layer in mlp.named_children():
        if isinstance(layer, nn.Linear):
            if layer.bias is None:
                raise ValueError(f"fused=True needs biased Linear layers in the {what}; pass fused=False")
            plan.append(("linear", prefix + (index, "weight"), prefix + (index, "bias")))
        elif isinstance(layer, nn.LayerNorm) and len(layer.normalized_shape) == 1 and layer.elementwise_affine \
                and layer.bias is not None:
            plan.append(("norm", prefix + (index, "weight"), prefix + (index, "bias"), layer.eps))
        elif not any(True for _ in layer.parameters()) and not isinstance(layer, (nn.Dropout, nn.modules.batchnorm._BatchNorm)):
            plan.append(("act", layer))
        else:
            raise ValueError(f"fused=True supports MLPs of Linear layers, LayerNorms over the last dimension and "
                             f"parameter-free activations; the {what} "
                             f"has {type(layer).__name__}: pass fused=False")
    return plan


def _run_plan(x: torch.Tensor, plan: list, params: TensorDictBase, stacked: bool) -> torch.Tensor:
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
    """How to evaluate a tanh-Normal MLP policy from a parameter TensorDict, without its TensorDict modules."""

    key: NestedKey
    """The policy's one input key."""
    plan: list
    """The MLP's steps (``_mlp_plan``)."""
    extractor: nn.Module
    """The ``NormalParamExtractor`` turning the MLP output into (loc, scale)."""
    head: nn.Module
    """The ``SafeProbabilisticModule`` holding the distribution class and its kwargs."""
    plain_tanh_normal: bool
    """Whether the distribution is TorchRL's ``TanhNormal`` on [-1, 1] without loc squashing: its pre-tanh
    Normal is then N(loc, scale) and its draw is replayed op for op by ``rsample_and_log_prob``."""

    def loc_scale(self, observation: torch.Tensor, params: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """The pre-tanh Normal's (loc, scale) when ``plain_tanh_normal``, else the extractor's outputs."""
        return self.extractor(_run_plan(observation, self.plan, params, False))

    def distribution(self, loc: torch.Tensor, scale: torch.Tensor):
        """The TorchRL distribution of the policy."""
        return self.head.distribution_class(loc=loc, scale=scale, **self.head.distribution_kwargs)

    def rsample_and_log_prob(self, loc: torch.Tensor, scale: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action and its log-probability, as ``TanhNormal.rsample_and_log_prob`` computes them.

        For the plain tanh-Normal the same operations in the same order (one standard-normal
        draw, ``loc + eps * scale``, the safe tanh, Normal log-density minus the tanh
        log-Jacobian 2 (log 2 - x - softplus(-2x))), without building the distribution
        objects, whose construction and checks cost about 0.2 ms each at these sizes.
        """
        if not self.plain_tanh_normal:
            return self.distribution(loc, scale).rsample_and_log_prob()
        eps = torch.empty(loc.shape, dtype=loc.dtype, device=loc.device).normal_()
        preimage = loc + eps * scale
        action = safetanh_noeps(preimage)
        normal = -((preimage - loc) ** 2) / (2 * scale**2) - scale.log() - math.log(math.sqrt(2 * math.pi))
        log_det = 2.0 * (math.log(2.0) - preimage - torch.nn.functional.softplus(-2.0 * preimage))
        return action, normal.sum(-1) - log_det.sum(-1)


def _is_plain_tanh_normal(head: nn.Module) -> bool:
    kwargs = dict(head.distribution_kwargs)
    low, high = torch.as_tensor(kwargs.pop("low", -1.0)), torch.as_tensor(kwargs.pop("high", 1.0))
    return (head.distribution_class is TanhNormal and bool((low == -1).all()) and bool((high == 1).all())
            and not kwargs.pop("tanh_loc", False) and kwargs.pop("safe_tanh", True) and not kwargs.pop("event_dims", None)
            and not set(kwargs) - {"upscale"})


def policy_plan(policy, what: str) -> PolicyPlan:
    """The plan of a ``ProbabilisticActor(TensorDictModule(nn.Sequential(MLP, NormalParamExtractor)))``."""
    head = policy.module[0] if isinstance(getattr(policy, "module", None), nn.ModuleList) else None
    body = head.module if isinstance(head, TensorDictModule) else None
    if not (isinstance(body, nn.Sequential) and len(body) == 2 and isinstance(body[0], MLP)
            and isinstance(body[1], NormalParamExtractor) and len(head.in_keys) == 1):
        raise ValueError(f"fused=True needs the {what} to be ProbabilisticActor(TensorDictModule(nn.Sequential(MLP, "
                         "NormalParamExtractor), one in_key)) as made by rus_coach.sac.make_sac_models; "
                         "pass fused=False for other policies")
    return PolicyPlan(head.in_keys[0], _mlp_plan(policy, body[0], what), body[1], policy.module[-1],
                      _is_plain_tanh_normal(policy.module[-1]))


class FusedSACLoss(SACLoss):
    """``SACLoss`` (v2, no value network) with the actor and critic terms computed by direct tensor operations.

    Args:
        actor_network: a TorchRL ``ProbabilisticActor`` whose first module is a
            ``TensorDictModule`` over one key wrapping ``nn.Sequential(MLP, NormalParamExtractor)``
            (the actor of ``rus_coach.sac.make_sac_models``).
        qvalue_network: a ``ValueOperator`` wrapping an ``MLP`` over (state keys..., action).
        fused: None (default): the direct computation where the networks and the value estimator
            allow it, TorchRL's ``SACLoss`` code otherwise; True: the direct computation or an error
            naming what stands in its way; False: TorchRL's code.
        hand_backward: in the direct computation, run each MLP (the actor on s and s' together, the N
            critics on (s, a) and (s, a~) together) as one node with a hand-written backward
            (``rus_coach.losses.mlp_stack``) where it is Linear [LayerNorm] ReLU/Tanh layers (default
            True); False: op by op through autograd (the same values, to float rounding).
        native: with ``hand_backward``, run the terms and their backward as one compiled C++ call each
            (``rus_coach.losses.native_sac``: the same operations and draws, no Python or autograd between
            them). None (default): where the networks allow it (plain MLPs, the default
            ``NormalParamExtractor`` mapping, mean reduction, l2, float32 on the CPU, no priority weights)
            and the extension builds, else the Python code; True: that or an error naming what stands in
            its way; False: the Python code.
        **sac_kwargs: any other ``SACLoss`` argument.

    Out keys: those of ``SACLoss`` (``loss_actor``, ``loss_qvalue``, ``loss_alpha``, and the
    diagnostics ``alpha`` and ``entropy``).

    Raises:
        ValueError: with ``fused=True``, for networks of another form (it names the part), a
            value network (SAC v1) or ``skip_done_states``; the TD(0) estimator is checked at
            the first call (``make_value_estimator`` may come after construction).

    ``fused`` (attribute): whether the direct computation applies to these networks; ``native``
    (attribute): whether it runs as the C++ step.

    Examples:
        >>> from rus_coach.losses.fused_sac import FusedSACLoss
        >>> from rus_coach.losses.testing import tiny_actor, tiny_batch, tiny_qvalue
        >>> loss = FusedSACLoss(tiny_actor(4, 2), tiny_qvalue(4, 2))
        >>> batch = tiny_batch(8, 4, 2)
        >>> sorted(k for k in loss(batch).keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    def __init__(self, actor_network, qvalue_network, *, fused: bool | None = None, hand_backward: bool = True,
                 native: bool | None = None, **sac_kwargs) -> None:
        if fused is not None and not isinstance(fused, bool):
            raise ValueError(f"fused must be True, False or None (fused where the networks allow), got {fused!r}")
        if not isinstance(hand_backward, bool):
            raise ValueError(f"hand_backward must be True or False, got {hand_backward!r}")
        if native is not None and not isinstance(native, bool):
            raise ValueError(f"native must be True, False or None (the C++ step where it applies), got {native!r}")
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        self.hand_backward = hand_backward
        self._fused_required = fused is True
        self.fused = fused is not False
        if self.fused:
            try:
                self._check_and_plan()
            except ValueError:
                if self._fused_required:
                    raise
                self.fused = False  # networks of another form: TorchRL's code, as SACLoss
        self._native_required = native is True
        self.native = False
        if native is not False:
            reason = self._native_obstacle()
            if reason is not None and self._native_required:
                raise ValueError(f"native=True: {reason}; pass native=None or False")
            self.native = reason is None

    def _check_and_plan(self) -> None:
        """Validate the networks' form and record how to run them from the loss's parameters."""
        if self._version != 2:
            raise ValueError("fused=True implements SAC v2 (no value network); pass fused=False")
        if self.skip_done_states:
            raise ValueError("fused=True does not implement skip_done_states; pass fused=False")
        self._actor = policy_plan(self.actor_network, "actor")
        self._actor_key = self._actor.key
        qvalue = self.qvalue_network
        if not isinstance(getattr(qvalue, "module", None), MLP):
            raise ValueError("fused=True needs a ValueOperator(MLP) critic; pass fused=False for other critics")
        self._q_keys = list(qvalue.in_keys)
        if self.tensor_keys.action not in self._q_keys:
            raise ValueError(f"the critic's in_keys {self._q_keys} must include the action {self.tensor_keys.action!r}")
        self._q_plan = _mlp_plan(qvalue, qvalue.module, "critic")
        self._actor_stack = supports(self._actor.plan) and self._actor.plain_tanh_normal
        self._q_stack = supports(self._q_plan)

    def _runs_fused(self) -> bool:
        """Whether this call takes the direct computation (the TD(0) estimator can be set after construction)."""
        if not self.fused:
            return False
        if isinstance(self.value_estimator, TD0Estimator):
            return True
        if self._fused_required:
            raise ValueError(f"fused=True implements the TD(0) target; the loss has "
                             f"{type(self.value_estimator).__name__}: pass fused=False")
        return False

    def _native_obstacle(self) -> str | None:
        """What keeps these networks and settings from the C++ step (None: nothing; the build is tried here)."""
        if not self.fused:
            return "the C++ step computes the fused terms, which these networks or settings do not allow"
        if not (self.hand_backward and self._actor_stack and self._q_stack):
            return ("the C++ step needs hand_backward=True and Linear [LayerNorm] ReLU/Tanh MLPs for the actor "
                    "(tanh-Normal on [-1, 1]) and the critics")
        mapping = self._actor.extractor.scale_mapping
        if type(mapping) is not biased_softplus:
            return (f"the C++ step implements NormalParamExtractor's biased softplus scale mapping, not "
                    f"{type(mapping).__name__}")
        if self.reduction != "mean" or self.loss_function not in DISTANCES:
            return (f"the C++ step implements reduction='mean' and loss_function in {DISTANCES}; got "
                    f"reduction={self.reduction!r}, loss_function={self.loss_function!r}")
        if any(p.dtype != torch.float32 or p.device.type != "cpu"
               for p in (*self.actor_network_params.values(True, True), *self.qvalue_network_params.values(True, True))):
            return "the C++ step runs float32 parameters on the CPU"
        try:
            native_module()
        except NativeUnavailable as error:
            return str(error)
        return None

    def _runs_native(self, tensordict: TensorDictBase) -> bool:
        """Whether this call takes the C++ step (the value estimator and priority weights are known only now)."""
        if not self.native or not self._runs_fused():
            return False
        if self._maybe_get_priority_weight(tensordict) is not None:
            if self._native_required:
                raise ValueError("native=True does not implement prioritized replay weights; pass native=None")
            return False
        return True

    def native_terms(self, tensordict: TensorDictBase, coach: tuple[torch.Tensor, torch.Tensor] | None = None,
                     coach_mask: torch.Tensor | None = None, kl_coef: float = 0.0,
                     gradients: dict[torch.Tensor, torch.Tensor] | None = None
                     ) -> tuple[TensorDictBase, torch.Tensor, torch.Tensor]:
        """``sac_terms`` by the C++ step (``rus_coach.losses.native_sac``), with the KL pull towards ``coach``
        = (loc, scale) of the coach policy on the rows where the float ``coach_mask`` [B] is 1, if given.

        Returns the SAC out keys (as ``sac_terms``), loss_coach_kl (kl_coef times the mean KL over marked
        rows) and that mean KL (a diagnostic); the priority key is set on ``tensordict`` as in ``sac_terms``.

        ``gradients`` (a dict, see :meth:`objective_and_gradients`): run the step's backward at once, with the
        incoming gradient 1 for each term (the sum of the ``loss_*`` terms), and put each parameter's gradient
        into it; the terms then come back without an autograd graph.
        """
        keys = self.value_estimator.tensor_keys
        next_td = tensordict.get("next")
        states, next_states, start, action_col = [], [], 0, None
        for key in self._q_keys:
            if key == self.tensor_keys.action:
                action_col = start
                continue
            value = tensordict.get(key)
            states.append(value)
            next_states.append(next_td.get(key))
            start += value.shape[-1]
        cat = (lambda parts: parts[0] if len(parts) == 1 else torch.cat(parts, -1))
        terminated = next_td.get(keys.terminated, None)
        terminated = next_td.get(keys.done) if terminated is None else terminated
        actor_layers = layer_params(self._actor.plan, self.actor_network_params)
        critic_layers = layer_params(self._q_plan, self.qvalue_network_params)
        target_layers = layer_params(self._q_plan, self.target_qvalue_network_params)
        placeholder = torch.empty(0)

        def flat(layers) -> list:
            return [t if t is not None else placeholder for w, b, nw, nb, _ in layers for t in (w, b, nw, nb)]

        def defined(layers) -> list:
            return [t for w, b, nw, nb, _ in layers for t in (w, b, nw, nb) if t is not None]

        actor_flat, critic_flat = flat(actor_layers), flat(critic_layers)
        actor_slots = [i for i, t in enumerate(actor_flat) if t is not placeholder]
        critic_slots = [i for i, t in enumerate(critic_flat) if t is not placeholder]
        parameters = (*defined(actor_layers), *defined(critic_layers), self.log_alpha)
        eps = (lambda layers: [float(e) if nw is not None else -1.0 for _, _, nw, _, e in layers])  # -1: no norm
        codes = (lambda plan: [0 if a == "relu" else 1 for a in activations(plan)])  # SacStep's activation codes
        mapping = self._actor.extractor.scale_mapping
        alpha = self._alpha
        with torch.no_grad():
            critic_state, next_critic_state = cat(states).detach(), cat(next_states).detach()
            actor_in = tensordict.get(self._actor_key).detach()
            next_actor_in = next_td.get(self._actor_key).detach()
            action = tensordict.get(self.tensor_keys.action).detach()
            reward = next_td.get(keys.reward).squeeze(-1)
            not_terminated = (~terminated.squeeze(-1)).int()
            targets = flat(target_layers)

        def arguments(params: tuple) -> tuple:
            actor_args, critic_args = list(actor_flat), list(critic_flat)
            params = iter(params)
            for i in actor_slots:
                actor_args[i] = next(params)
            for i in critic_slots:
                critic_args[i] = next(params)
            log_alpha = next(params)
            return (actor_in, next_actor_in, critic_state, next_critic_state, action, action_col, reward,
                    not_terminated, actor_args, eps(actor_layers), codes(self._actor.plan), critic_args, targets,
                    eps(critic_layers), codes(self._q_plan), DISTANCES.index(self.loss_function), alpha,
                    log_alpha, float(self.target_entropy), float(self.value_estimator.gamma), float(mapping.bias),
                    float(mapping.min_val), float(self._actor.extractor.scale_lb),
                    *(coach if coach is not None else (None, None)), coach_mask, float(kl_coef))

        positions = (*actor_slots, *(len(actor_flat) + i for i in critic_slots), len(actor_flat) + len(critic_flat))
        step = native_module().SacStep()
        if gradients is None:
            loss_actor, loss_qvalue, loss_alpha, loss_kl, kl, td_error, log_prob = NativeSACTerms.apply(
                step, arguments, positions, *parameters)
        else:  # what autograd would do with NativeSACTerms under total.backward(), without its graph
            with torch.no_grad():
                loss_actor, loss_qvalue, loss_alpha, loss_kl, kl, td_error, log_prob = step.forward(
                    *arguments(parameters))
                one = torch.ones((), dtype=loss_actor.dtype)
                grads = step.backward(one, one, one, one)
            for parameter, position in zip(parameters, positions):
                if parameter.requires_grad:
                    gradients[parameter] = grads[position]
        tensordict.set(self.tensor_keys.priority, td_error)
        out = TensorDict({"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha,
                          "alpha": alpha, "entropy": (-log_prob).mean()}, batch_size=[])
        return out, loss_kl, kl

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self._runs_fused():
            return super().forward(tensordict)
        if self._runs_native(tensordict):
            return self._native_forward(tensordict)
        return self.sac_terms(tensordict, *self.policy_pair(tensordict))

    def _native_forward(self, tensordict: TensorDictBase,
                        gradients: dict[torch.Tensor, torch.Tensor] | None = None) -> TensorDictBase:
        """``forward``'s out keys by the C++ step (``gradients``: as in :meth:`native_terms`)."""
        return self.native_terms(tensordict, gradients=gradients)[0]

    direct_gradients = True
    """Whether :meth:`objective_and_gradients` may compute this class's gradients without autograd: False for a
    subclass that writes its own ``forward`` (it may add terms the C++ step does not know), unless it sets it."""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "forward" in cls.__dict__ and "direct_gradients" not in cls.__dict__:
            cls.direct_gradients = False

    def objective_and_gradients(self, tensordict: TensorDictBase
                                ) -> tuple[TensorDictBase, dict[torch.Tensor, torch.Tensor]] | None:
        """``self(tensordict)``'s out keys (without autograd graph) and, per parameter that requires grad, the
        gradient of the sum of its ``loss_*`` terms: what ``self(tensordict)`` and ``backward`` of that sum give,
        by one C++ forward and backward with no autograd graph or engine between them.

        None (nothing computed) where that would not be what the module call does: the call would not take the
        C++ step, a subclass writes its own ``forward`` (``direct_gradients``), forward hooks other than
        TorchRL's target-update check are registered, grad mode is off, or no parameter requires grad; the
        caller then runs the module and ``backward`` (``rus_coach.sac.gradient_step`` does).
        """
        pre_hooks = list(self._forward_pre_hooks.values())
        if not (self.direct_gradients and torch.is_grad_enabled()) or self._forward_hooks \
                or any(hook is not _TARGET_UPDATER_CHECK for hook in pre_hooks) \
                or _global_forward_hooks or _global_forward_pre_hooks \
                or not any(p.requires_grad for p in self.parameters()) or not self._runs_native(tensordict):
            return None
        for hook in pre_hooks:  # the module call's own check (it warns where the targets have no updater)
            hook(self, (tensordict,))
        gradients = {}
        return self._native_forward(tensordict, gradients), gradients

    def policy_pair(self, tensordict: TensorDictBase) -> tuple[tuple[torch.Tensor, torch.Tensor], tuple | None]:
        """(loc, scale) of pi_theta(. | s) (differentiable) and, where one actor pass computes both, of
        pi_theta(. | s') (detached; else None, computed with the target)."""
        observation = tensordict.get(self._actor_key)
        if not (self.hand_backward and self._actor_stack):
            return self.policy_loc_scale(observation), None
        rows = observation.shape[0]
        both = torch.cat([observation, tensordict.get(("next", self._actor_key))]).detach()
        out = mlp_stack(both, layer_params(self._actor.plan, self.actor_network_params),
                        activations(self._actor.plan), StackLayout(weight_rows=slice(0, rows)))
        loc, scale = self._actor.extractor(out)
        return (loc[:rows], scale[:rows]), (loc[rows:].detach(), scale[rows:].detach())

    def sac_terms(self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor],
                  next_policy: tuple[torch.Tensor, torch.Tensor] | None = None) -> TensorDictBase:
        """``SACLoss.forward`` (v2) with (loc, scale) of pi_theta(. | s) on these rows given (and of
        pi_theta(. | s'), else computed here): the same terms, draws (the target's next action first, then the
        actor's) and reductions."""
        if self.hand_backward and self._q_stack:
            loss_qvalue, value_metadata, loss_actor, metadata_actor = self._critic_and_actor_terms(
                tensordict, policy, next_policy)
        else:
            loss_qvalue, value_metadata = self._qvalue_loss_with(tensordict, next_policy)
            loss_actor, metadata_actor = self._actor_loss_with(tensordict, policy)
        weights = self._maybe_get_priority_weight(tensordict)
        loss_alpha = self._reduce_loss(self._alpha_loss(log_prob=metadata_actor["log_prob"]), tensordict=tensordict,
                                       weights=weights)
        tensordict.set(self.tensor_keys.priority, value_metadata["td_error"])
        entropy = -metadata_actor["log_prob"]
        out = {"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha}
        if self.reduction == "none":
            td_out = TensorDict(out, batch_size=tensordict.batch_size)
            if self.scalar_output_mode == "non_tensor":
                td_out.set_non_tensor("alpha", self._alpha)
                td_out.set_non_tensor("entropy", entropy.detach().mean())
            return td_out
        return TensorDict({**out, "alpha": self._alpha, "entropy": entropy.detach().mean()}, batch_size=[])

    def policy_distribution(self, observation: torch.Tensor):
        """pi_theta(. | s) with the loss's live actor parameters (differentiable), as a TorchRL distribution."""
        return self._actor.distribution(*self.policy_loc_scale(observation))

    def policy_loc_scale(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(loc, scale) of pi_theta(. | s) with the loss's live actor parameters (differentiable)."""
        return self._actor.loc_scale(observation, self.actor_network_params)

    def qvalues(self, tensordict: TensorDictBase, action: torch.Tensor, params: TensorDictBase) -> torch.Tensor:
        """Q_i(s, a) of the N critics with ``params`` (stacked [N, ...]): a [N, B] tensor."""
        inputs = [action if key == self.tensor_keys.action else tensordict.get(key) for key in self._q_keys]
        x = torch.cat(inputs, -1)
        x = x.expand(self.num_qvalue_nets, *x.shape)
        return _run_plan(x, self._q_plan, params, True).squeeze(-1)

    def _target_value(self, tensordict: TensorDictBase, next_policy: tuple | None = None) -> torch.Tensor:
        """SAC v2's TD(0) target r + gamma (1 - terminated) (min_i Q'_i(s', a') - alpha log pi(a' | s')), [B];
        ``next_policy``: (loc, scale) of pi(. | s') where already computed."""
        keys = self.value_estimator.tensor_keys
        with torch.no_grad():
            next_td = tensordict.get("next")
            if next_policy is None:
                next_policy = self.policy_loc_scale(next_td.get(self._actor_key))
            next_action, next_log_prob = self._actor.rsample_and_log_prob(*next_policy)
            next_q = self.qvalues(next_td, next_action, self.target_qvalue_network_params)
            next_value = (next_q - self._alpha * next_log_prob).min(0)[0]
            reward = next_td.get(keys.reward).squeeze(-1)
            terminated = next_td.get(keys.terminated, None)
            terminated = next_td.get(keys.done) if terminated is None else terminated
            return reward + self.value_estimator.gamma * (~terminated.squeeze(-1)).int() * next_value

    def qvalue_v2_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        if not self._runs_fused():
            return super().qvalue_v2_loss(tensordict)
        return self._qvalue_loss_with(tensordict)

    def _qvalue_loss_with(self, tensordict: TensorDictBase, next_policy: tuple | None = None):
        """The critic term, sum_i (Q_i(s, a) - target)^2 reduced over rows, and the rows' |TD error|."""
        target_value = self._target_value(tensordict, next_policy)  # drawn first, as in SACLoss.forward
        pred_val = self.qvalues(tensordict, tensordict.get(self.tensor_keys.action), self.qvalue_network_params)
        return self._critic_term(tensordict, pred_val, target_value)

    def _critic_term(self, tensordict: TensorDictBase, pred_val: torch.Tensor, target_value: torch.Tensor):
        weights = self._maybe_get_priority_weight(tensordict)
        loss_qval = distance_loss(pred_val, target_value.expand_as(pred_val), loss_function=self.loss_function).sum(0)
        loss_qval = self._reduce_loss(loss_qval, tensordict=tensordict, weights=weights)
        return loss_qval, {"td_error": (pred_val - target_value).abs().detach().max(0)[0]}

    def _critic_and_actor_terms(self, tensordict: TensorDictBase, policy: tuple, next_policy: tuple | None):
        """Both terms with one pass of the N critics over (s, a) and (s, a~) (``mlp_stack``): the critic term's
        gradient reaches the critics' weights from the (s, a) rows only, the actor term's reaches a~ only (the
        critics detached there, as in ``SACLoss``). Draws as ``SACLoss``: the target's a' first, then a~."""
        target_value = self._target_value(tensordict, next_policy)
        action, log_prob = self._actor.rsample_and_log_prob(*policy)
        rows = action.shape[0]
        inputs, start, cols = [], 0, None
        for key in self._q_keys:
            value = tensordict.get(key)
            if key == self.tensor_keys.action:
                cols = slice(start, start + value.shape[-1])
            inputs.append(value)
            start += value.shape[-1]
        # the (s, a~) rows are the (s, a) rows with a~ in the action's columns: the state is multiplied once
        layout = StackLayout(weight_rows=slice(0, rows), input_rows=slice(rows, 2 * rows), input_cols=cols,
                             input_repeats_weight_rows=True)
        q = mlp_stack(torch.cat(inputs, -1).detach(), layer_params(self._q_plan, self.qvalue_network_params),
                      activations(self._q_plan), layout, input_port=action).squeeze(-1)
        loss_qval, value_metadata = self._critic_term(tensordict, q[:, :rows], target_value)
        weights = self._maybe_get_priority_weight(tensordict)
        loss_actor = self._reduce_loss(self._alpha * log_prob - q[:, rows:].min(0)[0], tensordict=tensordict,
                                       weights=weights)
        return loss_qval, value_metadata, loss_actor, {"log_prob": log_prob.detach()}

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        if not self._runs_fused():
            return super().actor_loss(tensordict)
        return self._actor_loss_with(tensordict, self.policy_loc_scale(tensordict.get(self._actor_key)))

    def _actor_loss_with(self, tensordict: TensorDictBase, policy: tuple[torch.Tensor, torch.Tensor]
                         ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """SAC's actor term alpha log pi(a~ | s) - min_i Q_i(s, a~), a~ drawn from ``policy`` = (loc, scale) of s."""
        weights = self._maybe_get_priority_weight(tensordict)
        action, log_prob = self._actor.rsample_and_log_prob(*policy)
        # critics' parameters detached: the actor term moves the actor only
        min_q = self.qvalues(tensordict, action, self._cached_detached_qvalue_params).min(0)[0]
        loss_actor = self._reduce_loss(self._alpha * log_prob - min_q, tensordict=tensordict, weights=weights)
        return loss_actor, {"log_prob": log_prob.detach()}
