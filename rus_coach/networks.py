"""The SAC networks ``agent.actor`` and ``agent.critic`` build by default (Hydra ``_target_`` factories).

As in TorchRL's sota-implementations/sac: a tanh-Normal actor (a TorchRL ``MLP`` to
(loc, scale) with ``NormalParamExtractor``, squashed into the action bounds) and
Q(s, a) critics (a TorchRL ``MLP`` on [observation, action]) with LayerNorm after
each hidden layer, as in RLPD (Ball et al. 2023), whose online batches also mix in
off-policy rows (our R^c) and whose Q overestimates without it.

A user's own network is any factory or class named by ``_target_``: the actor's is
called with ``action_spec`` (the env's unbatched bounded action spec) and the
section's other keys, and returns a TorchRL ``ProbabilisticActor`` or an
``nn.Module`` from the observation to (loc, scale) (then made tanh-Normal here); the
critic's is called with the section's keys and returns a ``TensorDictModule``
writing ``state_action_value`` or an ``nn.Module`` of (observation, action).
"""

from __future__ import annotations

from collections.abc import Sequence

from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictModuleBase
from torch import nn
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

OBSERVATION, ACTION = "observation", "action"
"""The env's keys the networks read."""


def tanh_normal_policy(module: nn.Module, action_spec) -> ProbabilisticActor:
    """``module`` (observation -> (loc, scale)) as a tanh-Normal actor within ``action_spec``'s bounds."""
    return ProbabilisticActor(
        TensorDictModule(module, in_keys=[OBSERVATION], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
        return_log_prob=False,
        default_interaction_type="random",
    )


def tanh_normal_actor(
    action_spec, hidden_sizes: Sequence[int] = (256, 256), min_scale: float = 1e-4
) -> ProbabilisticActor:
    """pi(a | s): an MLP (ReLU) to the pre-tanh Normal's (loc, scale), scale = softplus + ``min_scale``."""
    net = nn.Sequential(
        MLP(num_cells=list(hidden_sizes), out_features=2 * action_spec.shape[-1], activation_class=nn.ReLU),
        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=min_scale),
    )
    return tanh_normal_policy(net, action_spec)


def mlp_critic(hidden_sizes: Sequence[int] = (256, 256), layer_norm: bool = True) -> ValueOperator:
    """Q(s, a): an MLP (ReLU) on [observation, action]; ``layer_norm``: Linear -> LayerNorm -> ReLU per layer."""
    norm = (
        {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": h} for h in hidden_sizes]}
        if layer_norm
        else {}
    )
    return ValueOperator(
        MLP(num_cells=list(hidden_sizes), out_features=1, activation_class=nn.ReLU, **norm),
        in_keys=[OBSERVATION, ACTION],
    )


def as_actor(network, action_spec) -> ProbabilisticActor:
    """A factory's actor as TorchRL's: a ``ProbabilisticActor`` as it is, an ``nn.Module`` made tanh-Normal."""
    if isinstance(network, ProbabilisticActor):
        return network
    if isinstance(network, nn.Module):
        return tanh_normal_policy(network, action_spec)
    raise TypeError(
        f"agent.actor built a {type(network).__name__}: expected a ProbabilisticActor or an nn.Module "
        "from the observation to (loc, scale)"
    )


def as_critic(network) -> TensorDictModuleBase:
    """A factory's critic as TorchRL's: a ``TensorDictModule`` as it is, an ``nn.Module`` of (observation, action)
    wrapped in a ``ValueOperator``."""
    if isinstance(network, TensorDictModuleBase):
        return network
    if isinstance(network, nn.Module):
        return ValueOperator(network, in_keys=[OBSERVATION, ACTION])
    raise TypeError(
        f"agent.critic built a {type(network).__name__}: expected a TensorDictModule or an nn.Module "
        "of (observation, action)"
    )
