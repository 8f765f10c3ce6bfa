"""Soft Actor-Critic pieces from TorchRL: actor, critics, loss, target updater, optimisers.

``make_*`` factories in the style of TorchRL's sota-implementations/sac: a
tanh-Normal actor on the env's ``observation`` and clipped double Q critics on
(observation, action), ``SACLoss`` (as ``FusedSACLoss``, its batched-critic form
with the same values) with ``SoftUpdate`` targets, one Adam per loss term so
that each term only moves its own parameters.
"""

from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torch.optim.adam import _fused_adam  # the kernel call behind Adam(fused=True).step (fused_adam_step)
from torch.optim.optimizer import _global_optimizer_post_hooks, _global_optimizer_pre_hooks
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SoftUpdate

from rus_coach.losses.fused_sac import FusedSACLoss

GRAD_CLIPS = ("joint", "per_optimizer")
"""How ``optim.max_grad_norm`` applies: one norm over all SAC parameters, or one per optimiser."""


def make_sac_models(env, agent, device: str = "cpu") -> tuple[ProbabilisticActor, ValueOperator]:
    """Actor pi(a | s) (tanh-Normal within the action bounds) and one Q(s, a) template, shaped by ``agent``
    (the ``agent`` section, ``rus_coach.config.AgentSection``)."""
    action_spec = env.action_spec_unbatched if hasattr(env, "action_spec_unbatched") else env.action_spec
    action_dim = action_spec.shape[-1]
    hidden = list(agent.hidden_sizes)
    actor_net = nn.Sequential(
        MLP(num_cells=hidden, out_features=2 * action_dim, activation_class=nn.ReLU, device=device),
        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec.to(device),
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low.to(device), "high": action_spec.space.high.to(device)},
        return_log_prob=False,
        default_interaction_type="random",
    )
    # LayerNorm (optional): Linear -> LayerNorm -> ReLU per hidden layer, as in RLPD (Ball et al. 2023), whose
    # online batches also mix in off-policy rows (our R^c) and whose Q overestimates without it
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": h} for h in hidden]} \
        if agent.critic_layer_norm else {}
    qvalue = ValueOperator(
        MLP(num_cells=hidden, out_features=1, activation_class=nn.ReLU, device=device, **norm),
        in_keys=["observation", "action"],
    )
    # materialise the lazy layers with one fake step
    with torch.no_grad():
        fake = env.fake_tensordict().to(device)
        if fake.batch_dims:
            fake = fake[(0,) * fake.batch_dims]
        actor(fake)
        qvalue(fake)
    return actor, qvalue


def make_loss(actor, qvalue, agent, optim, loss_class=FusedSACLoss, **loss_kwargs):
    """SAC loss (``FusedSACLoss`` or a subclass, e.g. the coached loss) and its Polyak target updater, set by the
    ``agent`` and ``optim`` sections (``rus_coach.config.AgentSection``, ``OptimSection``)."""
    kwargs = dict(num_qvalue_nets=agent.num_qvalue_nets, loss_function="l2", alpha_init=agent.alpha_init,
                  delay_actor=False, delay_qvalue=True, fused=agent.fused_loss,
                  native=None if agent.native_loss else False)
    if agent.target_entropy is not None:
        kwargs["target_entropy"] = agent.target_entropy
    loss = loss_class(actor, qvalue, **{**kwargs, **loss_kwargs})  # explicit loss arguments win
    loss.make_value_estimator(gamma=agent.gamma)
    return loss, ForeachSoftUpdate(loss, eps=optim.target_update_polyak)


class ForeachSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` (theta' <- eps theta' + (1 - eps) theta) as one ``_foreach_lerp_`` over tensor lists
    gathered once: the same values as ``SoftUpdate.step`` (which lerps the same pairs through TensorDict's
    ``lerp_`` of their ``.data``; ``tests/test_gradient_step.py`` checks them bit for bit), without walking
    both TensorDicts on every update.

    The lists pair the tensors of the ``_sources`` and ``_targets`` TensorDicts that TorchRL's ``init_`` keeps;
    they are gathered again whenever those are rebuilt, so they follow the parent's own bookkeeping.
    """

    def step(self) -> None:
        if not self.initialized:
            return super().step()  # its error
        for name in self._target_names:  # as the parent: the loss's target parameters, read as it reads them
            getattr(self.loss_module, name)
        sources, targets = self._pairs()
        if any(t.requires_grad for t in targets):  # as the parent checks
            raise RuntimeError("the target parameter is part of a graph.")
        with torch.no_grad():  # the parent lerps their .data: the same values
            torch._foreach_lerp_(targets, sources, 1 - self.eps)

    def _pairs(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        held = (self._sources, self._targets)
        cached = self.__dict__.get("_foreach_pairs")
        if cached is None or cached[0][0] is not held[0] or cached[0][1] is not held[1]:
            sources, targets = [], []
            for key, source in held[0].items(True, True):
                key = key if isinstance(key, tuple) else (key,)
                sources.append(source)
                targets.append(held[1].get(("target_" + key[0], *key[1:])))
            cached = self.__dict__["_foreach_pairs"] = (held, (sources, targets))
        return cached[1]


def make_optimizers(loss, optim) -> dict[str, torch.optim.Optimizer]:
    """One Adam each for the actor, the critics and the temperature (``optim``: the ``optim`` section)."""
    def adam(params):
        return torch.optim.Adam(params, lr=optim.lr, fused=optim.fused_adam or None)

    return {
        "actor": adam(loss.actor_network_params.flatten_keys().values()),
        "qvalue": adam(loss.qvalue_network_params.flatten_keys().values()),
        "alpha": adam([loss.log_alpha]),
    }


def _adam_settings(group: dict) -> tuple:
    return (group["lr"], group["betas"], group["eps"], group["weight_decay"], group["amsgrad"], group["maximize"],
            group["fused"], group["capturable"], group["differentiable"], group.get("decoupled_weight_decay", False))


def fused_adam_step(optimizers, grad_scale: torch.Tensor | None = None) -> bool:
    """Step fused Adam optimisers with one kernel call over all their parameters; False (nothing done) where that
    would not be what each ``opt.step()`` does, which the caller then calls.

    ``grad_scale``: a 0-dim float tensor the kernel divides every gradient by before its step (and writes the
    quotient back to ``p.grad``), as a gradient scaler's unscaling does; ``gradient_step`` passes the reciprocal
    of a joint clip's coefficient, so the clip needs no pass of its own.

    Each ``torch.optim.Adam(fused=True)`` step is a round of Python, a profiler scope and one
    ``_fused_adam_`` call over its own tensors; the kernel updates each tensor from its own state
    only, so one call over the union gives the same values (``tests/test_gradient_step.py``
    checks them bit for bit, with other settings too). It applies where every group is fused with
    the same settings, a float ``lr`` and no AMSGrad; every parameter with a gradient is real,
    dense, in one optimiser only and has its state (the first ``opt.step()`` creates it); no step
    hooks are registered, ``step`` is not replaced on the instance (an LR scheduler wraps it), no
    gradient scaler has set ``grad_scale``/``found_inf`` and no CUDA graph is being captured. What it
    leaves out of ``Adam.step``: the ``Optimizer.step`` profiler scope and the profiler's
    labelling of the optimiser's state. ``_fused_adam`` is the function behind ``Adam.step`` in
    torch 2.13, the pinned version.
    """
    optimizers = list(optimizers)
    if not optimizers or _global_optimizer_pre_hooks or _global_optimizer_post_hooks \
            or (torch.cuda.is_available() and torch.cuda.is_current_stream_capturing()):
        return False
    settings, tensors, seen = None, ([], [], [], [], []), set()
    for opt in optimizers:
        if type(opt) is not torch.optim.Adam or opt._optimizer_step_pre_hooks or opt._optimizer_step_post_hooks \
                or "step" in vars(opt) or getattr(opt, "grad_scale", None) is not None \
                or getattr(opt, "found_inf", None) is not None:
            return False
        for group in opt.param_groups:
            group_settings = _adam_settings(group)
            settings = settings or group_settings
            if group_settings != settings or not group["fused"] or group["amsgrad"] \
                    or isinstance(group["lr"], torch.Tensor) or group["capturable"] or group["differentiable"]:
                return False
            for p in group["params"]:
                if p.grad is None:
                    continue
                state = opt.state.get(p)
                if not state or torch.is_complex(p) or p.grad.is_sparse or id(p) in seen:
                    return False
                seen.add(id(p))
                for bucket, value in zip(tensors, (p, p.grad, state["exp_avg"], state["exp_avg_sq"], state["step"])):
                    bucket.append(value)
    if not tensors[0]:
        return True
    lr, (beta1, beta2), eps, weight_decay, _, maximize, _, _, _, decoupled = settings
    params, grads, exp_avgs, exp_avg_sqs, steps = tensors
    with torch.no_grad():  # as Adam.step runs it
        _fused_adam(params, grads, exp_avgs, exp_avg_sqs, [], steps, grad_scale, None, amsgrad=False, has_complex=False,
                    beta1=beta1, beta2=beta2, lr=lr, weight_decay=weight_decay, eps=eps, maximize=maximize,
                    capturable=False, differentiable=False, decoupled_weight_decay=decoupled)
    return True


def _group_norms(params: dict[str, list]) -> dict[str, torch.Tensor]:
    """Each optimiser's gradient norm, as ``get_total_norm`` takes it: one ``_foreach_norm`` over every gradient
    where they share one device and dtype (the norms of the norms, stacked per optimiser), else its own."""
    grads = [p.grad for group in params.values() for p in group]
    if not grads or len({(g.device, g.dtype) for g in grads}) > 1 or any(g.is_sparse for g in grads):
        return {name: torch.nn.utils.get_total_norm([p.grad for p in group]) if group else torch.zeros(())
                for name, group in params.items()}
    tensor_norms = iter(torch._foreach_norm(grads))
    return {name: torch.linalg.vector_norm(torch.stack([next(tensor_norms) for _ in group])) if group
            else torch.zeros(()) for name, group in params.items()}


def _accumulate_grad(p: torch.Tensor, grad: torch.Tensor) -> None:
    """``p.grad`` as autograd's AccumulateGrad leaves it after a backward that gives ``p`` the gradient ``grad``:
    the tensor itself where its layout is the parameter's (else a copy in the parameter's layout), added to a
    gradient already there."""
    if p.grad is not None:
        p.grad += grad
    elif grad.stride() == p.stride():
        p.grad = grad
    else:
        p.grad = torch.empty_like(p).copy_(grad)


def _clip_coefficient(max_norm: float, total_norm: torch.Tensor) -> torch.Tensor | None:
    """``clip_grads_with_norm_``'s clamped coefficient min(max_norm / (norm + 1e-6), 1), or None where it is 1
    on the CPU (read there without a device sync): times 1 changes no float, so nothing is to be done."""
    coefficient = torch.clamp(max_norm / (total_norm + 1e-6), max=1.0)
    return None if total_norm.device.type == "cpu" and float(coefficient) == 1.0 else coefficient


def _clip_grads(params: list[torch.Tensor], max_norm: float, total_norm: torch.Tensor) -> None:
    """``clip_grads_with_norm_``, which leaves the gradients as they are where its clamped coefficient is 1
    (``_clip_coefficient``): the pass over the gradients is left out there."""
    if _clip_coefficient(max_norm, total_norm) is not None:
        torch.nn.utils.clip_grads_with_norm_(params, max_norm, total_norm)


def gradient_step(loss, optimizers: dict[str, torch.optim.Optimizer], target_updater: SoftUpdate, batch,
                  max_grad_norm: float, grad_clip: str) -> dict[str, float]:
    """One SAC update on ``batch``: the sum of the ``loss_*`` terms, clipped gradients, Adam, Polyak targets.

    ``grad_clip``: ``joint`` rescales all gradients by one norm, so a critic's large gradient also shrinks the
    actor's and the temperature's; ``per_optimizer`` clips each optimiser's parameters by their own norm.
    The returned diagnostics include ``grad_norm_<optimiser>``, each group's norm before clipping.

    The gradients are cleared (``set_to_none``), their norms taken (``_group_norms``) and Adam stepped
    (``fused_adam_step``, else each optimiser's ``step()``) for all optimisers at once: the same values as
    ``zero_grad``, ``get_total_norm`` and ``step()`` per optimiser, without three rounds of Python and
    profiler scopes of each per update. A joint clip is folded into that fused step (its ``grad_scale``): the
    clipped gradients to float rounding, without a pass of their own. Where the loss's C++ step applies, its
    terms and gradients come from one call (``FusedSACLoss.objective_and_gradients``) instead of
    ``loss(batch)`` and ``backward``: the same values, without the autograd graph and engine.
    """
    if grad_clip not in GRAD_CLIPS:
        raise ValueError(f"grad_clip={grad_clip!r}: expected one of {', '.join(GRAD_CLIPS)}")
    # the C++ step's terms and gradients in one call where they are what loss(batch) and backward give
    direct = loss.objective_and_gradients(batch) if isinstance(loss, FusedSACLoss) else None
    loss_td = loss(batch) if direct is None else direct[0]
    groups = {name: [p for group in opt.param_groups for p in group["params"]] for name, opt in optimizers.items()}
    for group in groups.values():
        for p in group:
            p.grad = None
    if direct is None:
        sum(v for k, v in loss_td.items() if k.startswith("loss_")).backward()
    else:
        for p, grad in direct[1].items():
            _accumulate_grad(p, grad)
    params = {name: [p for p in group if p.grad is not None] for name, group in groups.items()}
    stepped = [p for group in params.values() for p in group]
    norms = _group_norms(params)
    if grad_clip == "joint":
        # one coefficient for every gradient: fused Adam divides by its reciprocal in the step's own pass (the
        # same clipped gradients to float rounding, g / (1 / c) for g c; the kernel reads a float32 scale, so
        # other dtypes keep the clip's pass); else the clip's pass, then each step
        joint_norm = torch.linalg.vector_norm(torch.stack(list(norms.values())))
        coefficient = _clip_coefficient(max_grad_norm, joint_norm)
        folded = coefficient is not None and coefficient.dtype == torch.float32
        if coefficient is not None and not folded:
            torch.nn.utils.clip_grads_with_norm_(stepped, max_grad_norm, joint_norm)
        stepped_fused = fused_adam_step(optimizers.values(), grad_scale=coefficient.reciprocal() if folded else None)
        if folded and not stepped_fused:  # the fused call declined (nothing done): the clip, then each step()
            torch.nn.utils.clip_grads_with_norm_(stepped, max_grad_norm, joint_norm)
    else:
        for name, group in params.items():
            if group:
                _clip_grads(group, max_grad_norm, norms[name])
        stepped_fused = fused_adam_step(optimizers.values())
    if not stepped_fused:
        for opt in optimizers.values():
            opt.step()
    target_updater.step()
    out = {k: float(v.detach()) for k, v in loss_td.items()}
    out.update({f"grad_norm_{name}": float(norm) for name, norm in norms.items()})
    return out
