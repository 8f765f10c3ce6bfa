"""``rus_coach.sac.gradient_step``: how ``optim.max_grad_norm`` applies (``optim.grad_clip``)."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import SoftUpdate

from rus_coach.config import AgentSection, OptimSection
from rus_coach.losses.testing import tiny_actor, tiny_qvalue
from rus_coach.sac import ForeachSoftUpdate, fused_adam_step, gradient_step, make_loss, make_optimizers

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


def _reference_step(loss, optimizers, updater, batch, grad_clip) -> dict:
    """What gradient_step stands for, written out: zero_grad, each optimiser's get_total_norm,
    clip_grads_with_norm_ (each optimiser by its own norm, or all by their joint norm), each step(), the
    Polyak update. Returns the norms before clipping, per optimiser (and ``joint``)."""
    _gradients(loss, optimizers, batch)
    groups = {name: [p for group in opt.param_groups for p in group["params"] if p.grad is not None]
              for name, opt in optimizers.items()}
    norms = {name: torch.nn.utils.get_total_norm([p.grad for p in params]) for name, params in groups.items()}
    if grad_clip == "per_optimizer":
        for name, params in groups.items():
            torch.nn.utils.clip_grads_with_norm_(params, MAX_NORM, norms[name])
    else:
        norms["joint"] = torch.linalg.vector_norm(torch.stack(list(norms.values())))
        torch.nn.utils.clip_grads_with_norm_([p for params in groups.values() for p in params], MAX_NORM,
                                             norms["joint"])
    for opt in optimizers.values():
        opt.step()
    updater.step()
    return norms


def _other_adams(loss, **settings):
    """Three fused Adams as make_optimizers makes them, with other settings."""
    return {"actor": torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), fused=True, **settings),
            "qvalue": torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), fused=True, **settings),
            "alpha": torch.optim.Adam([loss.log_alpha], fused=True, **settings)}


OTHER_SETTINGS = {"defaults": {}, "others": dict(lr=1e-2, betas=(0.8, 0.9), eps=1e-6, weight_decay=0.1, maximize=True),
                  "decoupled": dict(lr=3e-3, weight_decay=0.05, decoupled_weight_decay=True)}


@pytest.mark.parametrize("settings", OTHER_SETTINGS.values(), ids=OTHER_SETTINGS.keys())
def test_one_fused_adam_call_gives_each_optimisers_own_step_bit_for_bit(settings):
    joint_loss, joint = _seeded_setup()
    own_loss, own = _seeded_setup()
    joint, own = _other_adams(joint_loss, **settings), _other_adams(own_loss, **settings)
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


def _paired_steps(grad_clip, steps=3):
    """``steps`` updates of two seeded copies on the critics' exploding batch, one by gradient_step, the other by
    ``_reference_step``, their returned norms equal bit for bit; after each, the reference's norms and both losses;
    at the end, a check that gradient_step's updates took the fused Adam call."""
    joint_loss, joint = _seeded_setup()
    own_loss, own = _seeded_setup()
    joint_updater, own_updater = SoftUpdate(joint_loss, eps=0.9), SoftUpdate(own_loss, eps=0.9)
    batch = _exploding_critic_batch()
    for _ in range(steps):
        torch.manual_seed(7)
        out = gradient_step(joint_loss, joint, joint_updater, batch, MAX_NORM, grad_clip)
        norms = _reference_step(own_loss, own, own_updater, batch, grad_clip)
        assert all(out[f"grad_norm_{name}"] == float(norms[name]) for name in own)
        yield norms, joint_loss, own_loss
    assert fused_adam_step(joint.values())  # the path the updates after the first took


def test_gradient_steps_take_the_joint_adam_call_and_give_each_optimisers_own_steps():
    """gradient_step from its second update on (the fused call) against zero_grad, get_total_norm and step() per
    optimiser: the same returned norms and the same parameters, bit for bit."""
    for _, joint_loss, own_loss in _paired_steps("per_optimizer"):
        for a, b in zip(joint_loss.parameters(), own_loss.parameters()):
            assert torch.equal(a, b)


def test_a_joint_clip_folded_into_the_fused_step_gives_the_clip_then_each_optimisers_step():
    """gradient_step with the joint clip (folded into the fused Adam call from the second update on, as its
    grad_scale) against zero_grad, one joint norm, clip_grads_with_norm_ and step() per optimiser: the same
    returned norms bit for bit, the clipped gradients and the parameters to float rounding, and a clip that
    really shrank the gradients (the critics' batch explodes)."""
    for norms, joint_loss, own_loss in _paired_steps("joint"):
        assert float(norms["joint"]) > 100 * MAX_NORM
        for a, b in zip(joint_loss.parameters(), own_loss.parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
            if b.grad is not None:
                torch.testing.assert_close(a.grad, b.grad, rtol=1e-6, atol=1e-9)
    assert any(not torch.equal(a, b) for a, b in zip(joint_loss.parameters(), _seeded_setup()[0].parameters()))


def test_a_joint_clip_in_float64_keeps_its_own_pass_and_gives_the_clip_then_each_step_bit_for_bit():
    """Fused Adam reads a float32 grad_scale: float64 gradients are clipped by their own pass before the step,
    as clip_grads_with_norm_ then each step() do, bit for bit."""
    def double_setup():
        loss, _ = _seeded_setup()
        loss = loss.double()
        return loss, make_optimizers(loss, OptimSection())

    (joint_loss, joint), (own_loss, own) = double_setup(), double_setup()
    joint_updater, own_updater = SoftUpdate(joint_loss, eps=0.9), SoftUpdate(own_loss, eps=0.9)
    batch = _exploding_critic_batch().apply(lambda t: t.double() if t.is_floating_point() else t)
    for _ in range(3):
        torch.manual_seed(7)
        gradient_step(joint_loss, joint, joint_updater, batch, MAX_NORM, "joint")
        _reference_step(own_loss, own, own_updater, batch, "joint")
        assert next(joint_loss.parameters()).dtype == torch.float64
        for a, b in zip(joint_loss.parameters(), own_loss.parameters(), strict=True):
            assert torch.equal(a, b)


@pytest.mark.parametrize("case", ["foreach", "another_lr", "step_hook", "scheduler", "amsgrad", "tensor_lr"])
def test_fused_adam_step_leaves_what_it_cannot_reproduce_to_each_optimisers_step(case):
    loss, optimizers = _seeded_setup(fused_adam=case != "foreach")
    if case in ("amsgrad", "tensor_lr"):
        optimizers = _other_adams(loss, **({"amsgrad": True} if case == "amsgrad" else {"lr": torch.tensor(1e-3)}))
    batch = _exploding_critic_batch()
    _gradients(loss, optimizers, batch)
    for opt in optimizers.values():
        opt.step()  # Adam's state exists: only the case itself stands in the way
    _gradients(loss, optimizers, batch)
    if case == "another_lr":
        optimizers["alpha"].param_groups[0]["lr"] *= 2
    if case == "step_hook":
        optimizers["actor"].register_step_post_hook(lambda *args: None)
    if case == "scheduler":  # wraps the optimiser's step on the instance: that wrapper must run
        torch.optim.lr_scheduler.StepLR(optimizers["qvalue"], step_size=10)
    before = [p.detach().clone() for p in loss.parameters()]
    assert fused_adam_step(optimizers.values()) is False
    assert all(torch.equal(b, p) for b, p in zip(before, loss.parameters()))


def test_foreach_soft_update_moves_the_targets_exactly_as_torchrl_soft_update():
    """make_loss's updater (one _foreach_lerp_ over lists gathered once) against TorchRL's SoftUpdate on a copy of
    the same loss: the same target parameters bit for bit after updates that moved the critics, and the lists
    follow the updater when TorchRL rebuilds its source and target TensorDicts."""
    foreach_loss, foreach = _seeded_setup()
    torch_loss, torch_optimizers = _seeded_setup()
    foreach_updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())[1]
    assert isinstance(foreach_updater, ForeachSoftUpdate)
    foreach_updater, torch_updater = ForeachSoftUpdate(foreach_loss, eps=0.9), SoftUpdate(torch_loss, eps=0.9)
    batch = _exploding_critic_batch()

    def targets(loss):
        return [t.clone() for t in loss.target_qvalue_network_params.values(True, True)]

    for step in range(3):
        if step == 2:  # TorchRL rebuilds these lazily: the gathered lists must follow
            for updater in (foreach_updater, torch_updater):
                updater.__dict__.pop("_sources_val")
                updater.__dict__.pop("_targets_val")
        for loss, optimizers, updater in ((foreach_loss, foreach, foreach_updater),
                                          (torch_loss, torch_optimizers, torch_updater)):
            torch.manual_seed(7)
            before = targets(loss)
            gradient_step(loss, optimizers, updater, batch, MAX_NORM, "joint")
            assert any(not torch.equal(a, b) for a, b in zip(before, targets(loss)))
        for a, b in zip(targets(foreach_loss), targets(torch_loss), strict=True):
            assert torch.equal(a, b)


def test_gradient_steps_by_the_direct_path_are_those_of_the_module_call_and_backward_bit_for_bit(cpp_step):
    """The C++ step's one-call terms and gradients (``objective_and_gradients``) against ``loss(batch)`` and
    ``backward`` (the direct path turned off on one copy): the same returned figures and parameters."""
    runs = []
    for direct in (True, False):
        torch.manual_seed(1)
        loss, updater = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
        assert loss.native
        loss.direct_gradients = direct
        optimizers = make_optimizers(loss, OptimSection())
        torch.manual_seed(7)
        outs = [gradient_step(loss, optimizers, updater, _exploding_critic_batch(), MAX_NORM, "joint")
                for _ in range(4)]
        runs.append((outs, [p.detach().clone() for p in loss.parameters()]))
    assert runs[0][0] == runs[1][0]
    assert all(torch.equal(a, b) for a, b in zip(runs[0][1], runs[1][1]))


@pytest.mark.parametrize("scale", [0.5, 1.0, 2.0], ids=["under", "at", "over"])
def test_clipping_leaves_gradients_under_the_norm_as_they_are_and_scales_those_over_as_torch_does(scale):
    from rus_coach.sac import _clip_grads

    generator = torch.Generator().manual_seed(3)
    grads = [torch.randn(7, 5, generator=generator), torch.randn(5, generator=generator)]
    norm = torch.nn.utils.get_total_norm(grads)
    max_norm = float(norm) / scale  # the norm at `scale` times the ceiling
    ours = [torch.nn.Parameter(torch.zeros_like(g)) for g in grads]
    torchs = [torch.nn.Parameter(torch.zeros_like(g)) for g in grads]
    for a, b, g in zip(ours, torchs, grads):
        a.grad, b.grad = g.clone(), g.clone()
    _clip_grads(ours, max_norm, norm)
    torch.nn.utils.clip_grads_with_norm_(torchs, max_norm, norm)
    assert all(torch.equal(a.grad, b.grad) for a, b in zip(ours, torchs))
    assert all(torch.equal(a.grad, g) for a, g in zip(ours, grads)) == (scale < 1.0)  # at the ceiling: 1e-6 below 1
