"""Tiny TorchRL modules for the losses' examples and the tests, and the overrides of a tiny training run (tests and
benchmarks/process_exit.py); not used in training."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator


def tiny_actor(obs_dim: int, action_dim: int, hidden: int = 16) -> ProbabilisticActor:
    """A tanh-Normal actor on ``observation`` with actions in [-1, 1]^action_dim."""
    net = nn.Sequential(
        MLP(in_features=obs_dim, out_features=2 * action_dim, num_cells=[hidden]), NormalParamExtractor()
    )
    spec = Bounded(-1.0, 1.0, shape=(action_dim,))
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
    )


def tiny_qvalue(obs_dim: int, action_dim: int, hidden: int = 16, layer_norm: bool = False) -> ValueOperator:
    """A Q(s, a) network on (``observation``, ``action``); ``layer_norm``: Linear -> LayerNorm -> activation."""
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": {"normalized_shape": hidden}} if layer_norm else {}
    return ValueOperator(
        MLP(in_features=obs_dim + action_dim, out_features=1, num_cells=[hidden], **norm),
        in_keys=["observation", "action"],
    )


class _ConcatCritic(nn.Module):
    """A critic that is not a TorchRL MLP: one Linear layer on [observation, action]."""

    def __init__(self, obs_dim: int, action_dim: int) -> None:
        super().__init__()
        self.linear = nn.Linear(obs_dim + action_dim, 1)

    def forward(self, observation, action):
        return self.linear(torch.cat([observation, action], -1))


def own_critic(obs_dim: int, action_dim: int) -> ValueOperator:
    """A user's own Q(s, a) module (not an MLP), as the fused SAC path cannot batch it."""
    return ValueOperator(_ConcatCritic(obs_dim, action_dim), in_keys=["observation", "action"])


def tiny_batch(n: int, obs_dim: int, action_dim: int, coach_rows: int = 0) -> TensorDict:
    """A random batch of ``n`` transitions whose first ``coach_rows`` rows are marked ``is_coach``."""
    return TensorDict(
        {
            "observation": torch.randn(n, obs_dim),
            "action": torch.rand(n, action_dim) * 2 - 1,
            "is_coach": (torch.arange(n) < coach_rows).unsqueeze(-1),
            ("next", "observation"): torch.randn(n, obs_dim),
            ("next", "reward"): torch.randn(n, 1),
            ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
        },
        [n],
    )


TINY_SIZES = [
    "collector.init_random_frames=32",
    "collector.frames_per_batch=8",
    "env.num_envs=4",
    "replay_buffer.batch_size=16",
    "agent.actor.hidden_sizes=[32,32]",
    "agent.critic.hidden_sizes=[32,32]",
    "logger.log_every=16",
]
"""The sizes of a tiny run (part of ``TINY``; tests/test_reproduction.py's runs use them too): 4 cells, 32 random steps
before the updates, batches of 16, small networks, a log row every 16 steps."""
TINY = [
    "total_steps=96",
    *TINY_SIZES,
    "logger.checkpoint_every=32",
    "logger.eval_trials=2",
    "logger.eval_references=false",
    "logger.curve_trials=2",
    "logger.eval_every=0",
    "logger.wandb.mode=disabled",
]
"""Settings of every tiny training run: 96 env steps on 4 cells, small networks, two evaluation trials, no
learning-speed evaluations (they cost a tiny run about 2 s; the shared runs and the tests of the curve turn them
on, with two trials), no reference policies (the shared uncoached run evaluates them)."""
