"""Soft Actor-Critic assembled from TorchRL: networks from the config, loss, target updater, optimisers, one update.

``make_*`` factories in the style of TorchRL's sota-implementations/sac: the actor and
critics that ``agent.actor`` / ``agent.critic`` name (``rus_coach.networks`` by
default), ``SACLoss`` (as ``BatchedSACLoss``: its critics batched where the networks
allow it) with ``SoftUpdate`` targets, and one Adam per loss term so that each term
only moves its own parameters.
"""

from __future__ import annotations

import torch
from hydra.utils import instantiate
from torchrl.objectives import SoftUpdate

from rus_coach.losses.batched_sac import BatchedSACLoss
from rus_coach.networks import as_actor, as_critic


def make_sac_models(env, agent, device: str = "cpu"):
    """The actor pi(a | s) and one Q(s, a) template that ``agent.actor`` and ``agent.critic`` build (``agent``: the
    ``agent`` section, ``rus_coach.config.AgentSection``), on ``device``, their lazy layers materialised."""
    action_spec = (env.action_spec_unbatched if hasattr(env, "action_spec_unbatched") else env.action_spec).to(device)
    # each section as a partial call (its nested _target_s built, lists as lists), then given what the env says
    actor = as_actor(instantiate(agent.actor, _partial_=True, _convert_="all")(action_spec=action_spec), action_spec)
    qvalue = as_critic(instantiate(agent.critic, _convert_="all"))
    actor, qvalue = actor.to(device), qvalue.to(device)
    with torch.no_grad():  # materialise the lazy layers with one fake step
        fake = env.fake_tensordict().to(device)
        if fake.batch_dims:
            fake = fake[(0,) * fake.batch_dims]
        actor(fake)
        qvalue(fake)
    return actor, qvalue


def make_loss(actor, qvalue, agent, optim, loss_class=BatchedSACLoss, **loss_kwargs):
    """SAC loss (``BatchedSACLoss`` or a subclass, e.g. the coached loss) and its Polyak target updater, set by the
    ``agent`` and ``optim`` sections (``rus_coach.config.AgentSection``, ``OptimSection``)."""
    kwargs = dict(
        num_qvalue_nets=agent.num_qvalue_nets,
        loss_function="l2",
        alpha_init=agent.alpha_init,
        delay_actor=False,
        delay_qvalue=True,
    )
    if agent.target_entropy is not None:
        kwargs["target_entropy"] = agent.target_entropy
    loss = loss_class(actor, qvalue, **{**kwargs, **loss_kwargs})  # explicit loss arguments win
    loss.make_value_estimator(gamma=agent.gamma)
    return loss, SoftUpdate(loss, eps=optim.target_update_polyak)


def make_optimizers(loss, optim) -> dict[str, torch.optim.Optimizer]:
    """One Adam each for the actor, the critics and the temperature (``optim``: the ``optim`` section)."""

    def adam(params):
        return torch.optim.Adam(params, lr=optim.lr, fused=optim.fused_adam or None)

    return {
        "actor": adam(loss.actor_network_params.flatten_keys().values()),
        "qvalue": adam(loss.qvalue_network_params.flatten_keys().values()),
        "alpha": adam([loss.log_alpha]),
    }


def gradient_step(
    loss,
    optimizers: dict[str, torch.optim.Optimizer],
    target_updater: SoftUpdate,
    batch,
    max_grad_norm: float,
    joint_clip: bool = False,
) -> dict[str, float]:
    """One SAC update on ``batch``: the sum of the ``loss_*`` terms, clipped gradients, Adam, Polyak targets.

    ``joint_clip``: rescale all gradients by one norm, so a critic's large gradient also shrinks the actor's
    and the temperature's (``optim.grad_clip=joint``); else each optimiser's parameters by their own norm.
    The returned values are the loss's out keys and ``grad_norm_<optimiser>``, each norm before clipping.
    """
    out = loss(batch)
    for opt in optimizers.values():
        opt.zero_grad(set_to_none=True)
    sum(value for key, value in out.items() if key.startswith("loss_")).backward()
    params = {
        n: [p for g in opt.param_groups for p in g["params"] if p.grad is not None] for n, opt in optimizers.items()
    }
    norms = {name: torch.nn.utils.get_total_norm([p.grad for p in group]) for name, group in params.items()}
    if joint_clip:  # one group of every gradient, clipped by the norm of the optimisers' norms
        params = {"joint": [p for group in params.values() for p in group]}
        clip_norms = {"joint": torch.linalg.vector_norm(torch.stack(list(norms.values())))}
    for name, group in params.items():
        torch.nn.utils.clip_grads_with_norm_(group, max_grad_norm, (clip_norms if joint_clip else norms)[name])
    for opt in optimizers.values():
        opt.step()
    target_updater.step()
    logged = {key: float(value.detach()) for key, value in out.items()}
    return logged | {f"grad_norm_{name}": float(norm) for name, norm in norms.items()}
