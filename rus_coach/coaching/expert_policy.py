"""The approximate expert policy pi(a | s, theta_hat*), fitted by maximum likelihood on coach data.

It has the actor's parameterisation (a tanh-Normal policy on the RL state) and is
refitted after each coaching session on all (s, a^c) pairs of the coach replay
buffer, warm-started from its previous parameters (from the actor's, the first time).
"""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor
from torchrl.envs.utils import ExplorationType, set_exploration_type

from rus_coach.coaching.config import ACTION_EDGE
from rus_coach.losses.batched_sac import policy_plan


def make_expert_policy(actor, min_scale: float):
    """A frozen copy of ``actor`` (same parameterisation) whose pre-tanh scale is floored at ``min_scale``.

    Fitted by maximum likelihood on the handful of steps of the first sessions, a free
    scale collapses towards zero (the NLL runs to -20), and KL(pi_theta || pi_coach)
    then grows like 1 / scale^2 and swamps the SAC loss on coach batches. The floor
    keeps the expert's preferences firm but finite.
    """
    if not min_scale > 0:
        raise ValueError(f"min_scale must be > 0, got {min_scale!r}")
    expert = copy.deepcopy(actor).requires_grad_(False)
    extractors = [m for m in expert.modules() if isinstance(m, NormalParamExtractor)]
    if not extractors:
        raise ValueError("make_expert_policy needs an actor with a NormalParamExtractor (loc, scale) head")
    for extractor in extractors:
        extractor.scale_lb = float(min_scale)
    return expert


def fit_expert_policy(
    policy,
    observations: torch.Tensor,
    actions: torch.Tensor,
    *,
    steps: int,
    batch_size: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
    action_edge: float = ACTION_EDGE,
) -> float:
    """Maximise the mean log-likelihood of ``actions`` [N, A] given ``observations`` [N, D]; returns the final NLL.

    ``action_edge``: actions are clamped to [-edge, edge] first. At the default 0.999 a coach action at
    a bound (the controller's largest increment, frequent in coach data: benchmarks/results/pilot_50k/)
    puts the expert's pre-tanh mean near atanh(0.999) = 3.8, where a policy that matches it
    has a tanh-space log-density of ~+6.5 per dimension; a smaller edge keeps the expert's means
    where the actor can follow them without saturating.
    """
    if len(observations) != len(actions) or len(actions) == 0:
        raise ValueError("fit_expert_policy needs as many observations as actions, at least one")
    if not 0 < action_edge < 1:
        raise ValueError(f"action_edge must be in (0, 1), got {action_edge!r}")
    params = [p for p in policy.parameters()]
    for p in params:
        p.requires_grad_(True)
    # fused Adam: one kernel over the parameters instead of a Python loop over them
    optimiser = torch.optim.Adam(params, lr=lr, fused=True)
    generator = torch.Generator().manual_seed(seed)
    target = actions.float().clamp(-action_edge, action_edge)
    log_prob = _log_prob_of(policy)
    nll = torch.tensor(float("nan"))
    for _ in range(steps):
        index = torch.randint(len(target), (min(batch_size, len(target)),), generator=generator)
        nll = -log_prob(observations[index].float(), target[index]).mean()
        optimiser.zero_grad()
        nll.backward()
        optimiser.step()
    for p in params:
        p.requires_grad_(False)
    return float(nll.detach())


def _log_prob_of(policy):
    """log pi(a | s) [B] of ``policy`` for observations [B, D] and actions [B, A], differentiable.

    For the default actor's form (``rus_coach.networks.tanh_normal_actor``) its MLP and distribution are called
    directly (``batched_sac.policy_plan``: the same operations as ``get_dist``, without the TensorDict modules
    around them); any other policy through ``get_dist``.
    """
    try:
        plan = policy_plan(policy, "expert policy")
    except ValueError:  # another architecture: TorchRL's own path

        def through_modules(observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
            with set_exploration_type(ExplorationType.RANDOM):
                dist = policy.get_dist(TensorDict({"observation": observation}, batch_size=[len(observation)]))
            return dist.log_prob(action)

        return through_modules
    params = TensorDict.from_module(policy)  # the policy's own parameters (their gradients reach them)

    def direct(observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return plan.distribution(*plan.loc_scale(observation, params)).log_prob(action)

    return direct
