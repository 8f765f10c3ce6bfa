"""Tiny TorchRL modules for examples and tests of the losses (not used in training)."""

from __future__ import annotations

from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator


def tiny_actor(obs_dim: int, action_dim: int, hidden: int = 16) -> ProbabilisticActor:
    """A tanh-Normal actor on ``observation`` with actions in [-1, 1]^action_dim."""
    net = nn.Sequential(MLP(in_features=obs_dim, out_features=2 * action_dim, num_cells=[hidden]),
                        NormalParamExtractor())
    spec = Bounded(-1.0, 1.0, shape=(action_dim,))
    return ProbabilisticActor(TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
                              in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                              distribution_kwargs={"low": spec.space.low, "high": spec.space.high})


def tiny_qvalue(obs_dim: int, action_dim: int, hidden: int = 16, layer_norm: bool = False) -> ValueOperator:
    """A Q(s, a) network on (``observation``, ``action``); ``layer_norm``: Linear -> LayerNorm -> activation."""
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": {"normalized_shape": hidden}} if layer_norm else {}
    return ValueOperator(MLP(in_features=obs_dim + action_dim, out_features=1, num_cells=[hidden], **norm),
                         in_keys=["observation", "action"])
