"""``rus_coach.sac.gradient_step``: how ``optim.max_grad_norm`` applies (``optim.grad_clip``)."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import SoftUpdate

from rus_coach.config import AgentSection, OptimSection
from rus_coach.losses.testing import tiny_actor, tiny_qvalue
from rus_coach.sac import fused_adam_step, gradient_step, make_loss, make_optimizers

OBS, ACT = 5, 3
MAX_NORM = 1.0


def _exploding_critic_batch(n=32):
    """Rewards of 1e4: the critics' gradient is orders of magnitude above the actor's."""
    torch.manual_seed(0)
    return TensorDict({
        "observation": torch.randn(n, OBS), "action": torch.rand(n, ACT) * 2 - 1,
        ("next", "observation"): torch.randn(n, OBS), ("next", "reward"): torch.full((n, 1), 1e4),
        ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
        ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool)}, [n])


def _clipped_norms(grad_clip):
    """Returned (pre-clip) norms and the norms of the gradients Adam stepped with, per optimiser."""
    torch.manual_seed(1)
    loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
    optimizers = make_optimizers(loss, OptimSection())
    out = gradient_step(loss, optimizers, updater, _exploding_critic_batch(), MAX_NORM, grad_clip=grad_clip)
    stepped = {name: float(torch.nn.utils.get_total_norm(
        [p.grad for g in opt.param_groups for p in g["params"]])) for name, opt in optimizers.items()}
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


def test_unknown_grad_clip_is_refused_before_any_step():
    loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
    optimizers = make_optimizers(loss, OptimSection())
    before = [p.detach().clone() for p in loss.parameters()]
    with pytest.raises(ValueError, match="grad_clip='both'.*joint, per_optimizer"):
        gradient_step(loss, optimizers, updater, _exploding_critic_batch(), MAX_NORM, grad_clip="both")
    assert all(torch.equal(b, p) for b, p in zip(before, loss.parameters()))


def _seeded_setup(**optim):
    torch.manual_seed(1)
    loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
    return loss, make_optimizers(loss, OptimSection(**optim))


def _gradients(loss, optimizers, batch):
    for opt in optimizers.values():
        opt.zero_grad(set_to_none=True)
    torch.manual_seed(7)  # the same actions drawn for both setups
    loss_td = loss(batch)
    sum(v for k, v in loss_td.items() if k.startswith("loss_")).backward()


def test_one_fused_adam_call_gives_each_optimisers_own_step_bit_for_bit():
    joint_loss, joint = _seeded_setup()
    own_loss, own = _seeded_setup()
    batch = _exploding_critic_batch()
    for step in range(4):
        _gradients(joint_loss, joint, batch)
        _gradients(own_loss, own, batch)
        # the first step creates Adam's state, which only opt.step() does: the joint call declines it
        assert fused_adam_step(joint.values()) is (step > 0)
        if step == 0:
            for opt in joint.values():
                opt.step()
        for opt in own.values():
            opt.step()
        for a, b in zip(joint_loss.parameters(), own_loss.parameters()):
            assert torch.equal(a, b)
        for name in own:
            for a, b in zip(joint[name].state.values(), own[name].state.values()):
                assert all(torch.equal(a[key], b[key]) for key in b)
    assert any(not torch.equal(a, b) for a, b in zip(joint_loss.parameters(), _seeded_setup()[0].parameters()))


@pytest.mark.parametrize("case", ["foreach", "another_lr", "step_hook"])
def test_fused_adam_step_leaves_what_it_cannot_reproduce_to_each_optimisers_step(case):
    loss, optimizers = _seeded_setup(fused_adam=case != "foreach")
    batch = _exploding_critic_batch()
    _gradients(loss, optimizers, batch)
    for opt in optimizers.values():
        opt.step()  # Adam's state exists: only the case itself stands in the way
    _gradients(loss, optimizers, batch)
    if case == "another_lr":
        optimizers["alpha"].param_groups[0]["lr"] *= 2
    if case == "step_hook":
        optimizers["actor"].register_step_post_hook(lambda *args: None)
    before = [p.detach().clone() for p in loss.parameters()]
    assert fused_adam_step(optimizers.values()) is False
    assert all(torch.equal(b, p) for b, p in zip(before, loss.parameters()))
