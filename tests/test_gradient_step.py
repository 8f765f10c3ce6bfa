"""``rus_coach.losses.sac.gradient_step``: how ``optim.max_grad_norm`` applies (``optim.grad_clip``), and the
Polyak targets."""

import pytest
import torch
from tensordict import TensorDict

from rus_coach.config import AgentSection, OptimSection
from rus_coach.testing import tiny_actor, tiny_qvalue
from rus_coach.losses.sac import gradient_step, make_loss, make_optimizers

OBS, ACT = 5, 3
MAX_NORM = 1.0


def _exploding_critic_batch(n=32):
    """Rewards of 1e4: the critics' gradient is orders of magnitude above the actor's."""
    torch.manual_seed(0)
    return TensorDict(
        {
            "observation": torch.randn(n, OBS),
            "action": torch.rand(n, ACT) * 2 - 1,
            ("next", "observation"): torch.randn(n, OBS),
            ("next", "reward"): torch.full((n, 1), 1e4),
            ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
        },
        [n],
    )


def _clipped_norms(grad_clip):
    """Returned (pre-clip) norms and the norms of the gradients Adam stepped with, per optimiser."""
    torch.manual_seed(1)
    loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
    optimizers = make_optimizers(loss, OptimSection())
    out = gradient_step(loss, optimizers, updater, _exploding_critic_batch(), MAX_NORM, joint_clip=grad_clip == "joint")
    stepped = {
        name: float(torch.nn.utils.get_total_norm([p.grad for g in opt.param_groups for p in g["params"]]))
        for name, opt in optimizers.items()
    }
    return {name: out[f"grad_norm_{name}"] for name in optimizers}, stepped


def test_joint_clip_shrinks_the_actor_gradient_with_the_exploding_critics():
    raw, stepped = _clipped_norms("joint")
    assert raw["qvalue"] > 100 * raw["actor"] and raw["actor"] > 0
    scale = MAX_NORM / float(torch.linalg.vector_norm(torch.tensor(list(raw.values()))))
    for name in raw:
        assert stepped[name] == pytest.approx(raw[name] * scale, rel=1e-4)
    assert stepped["actor"] < 0.01 * raw["actor"]


def test_per_optimizer_clip_leaves_the_actor_gradient_whole_when_the_critics_explode():
    raw, stepped = _clipped_norms("per_optimizer")
    assert raw["qvalue"] > 100 * MAX_NORM
    assert stepped["qvalue"] == pytest.approx(MAX_NORM, rel=1e-4)
    for name in ("actor", "alpha"):
        assert stepped[name] == pytest.approx(min(raw[name], MAX_NORM), rel=1e-4)
    assert stepped["actor"] > 0


def test_a_step_moves_each_target_critic_by_polyak_averaging_towards_its_updated_critic():
    torch.manual_seed(1)
    optim = OptimSection(target_update_polyak=0.9)
    loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), optim)
    optimizers = make_optimizers(loss, optim)
    targets = {k: v.detach().clone() for k, v in loss.target_qvalue_network_params.flatten_keys().items()}
    gradient_step(loss, optimizers, updater, _exploding_critic_batch(), MAX_NORM)
    critics = loss.qvalue_network_params.flatten_keys()
    moved = 0
    for key, after in loss.target_qvalue_network_params.flatten_keys().items():
        expected = 0.9 * targets[key] + 0.1 * critics[key].detach()
        torch.testing.assert_close(after, expected)
        moved += not torch.equal(after, targets[key])
    assert moved > 0
