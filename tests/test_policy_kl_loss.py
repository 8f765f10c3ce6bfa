"""PolicyKLLoss: a TorchRL loss of its own, composed with TorchRL's SACLoss and with BatchedSACLoss."""

import copy
import doctest

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss

import rus_coach.losses.policy_kl as policy_kl
from rus_coach.losses import BatchedSACLoss, CoachedSACLoss, PolicyKLLoss, normal_kl
from rus_coach.testing import own_critic, tiny_actor, tiny_batch, tiny_qvalue

OBS, ACT, N, MARKED = 5, 3, 16, 6


def _batch(marked=MARKED):
    torch.manual_seed(0)
    return tiny_batch(N, OBS, ACT, coach_rows=marked)


def _policies():
    torch.manual_seed(1)
    return tiny_actor(OBS, ACT), tiny_actor(OBS, ACT)


def _reference_kl(actor, coach, batch):
    """Per-row KL from the two policies' own TorchRL distributions."""
    p, q = actor.get_dist(batch).root_dist, coach.get_dist(batch).root_dist
    return normal_kl(p.loc, p.scale, q.loc, q.scale)


def test_doctest_example_runs():
    assert doctest.testmod(policy_kl).failed == 0


def test_kl_is_the_closed_form_between_the_policies_pre_tanh_normals():
    actor, coach = _policies()
    loss, batch = PolicyKLLoss(actor, coach, kl_coef=2.0), _batch()
    expected = _reference_kl(actor, coach, batch)
    assert torch.allclose(loss.kl(batch), expected, atol=1e-6)
    out = loss(batch)
    assert float(out["coach_kl"]) == pytest.approx(float(expected[:MARKED].mean()), rel=1e-5)
    assert float(out["loss_coach_kl"]) == pytest.approx(2.0 * float(expected[:MARKED].mean()), rel=1e-5)
    assert float(out["coach_fraction"]) == pytest.approx(MARKED / N)


def test_policies_of_another_form_are_read_through_their_distributions():
    """An actor that is not a TorchRL MLP takes the get_dist path, with the same closed form."""
    torch.manual_seed(2)
    net = nn.Sequential(nn.Linear(OBS, 2 * ACT), NormalParamExtractor())
    own = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
    )
    coach = copy.deepcopy(own)
    nn.init.normal_(coach.module[0].module[0].weight)
    loss, batch = PolicyKLLoss(own, coach), _batch()
    assert torch.allclose(loss.kl(batch), _reference_kl(own, coach, batch), atol=1e-6)
    loss(batch)["loss_coach_kl"].backward()
    assert net[0].weight.grad is not None and net[0].weight.grad.abs().sum() > 0


@pytest.mark.parametrize("reduction", ["mean", "sum", "none"])
def test_every_reduction_counts_marked_rows_only(reduction):
    actor, coach = _policies()
    batch = _batch()
    kl = _reference_kl(actor, coach, batch).detach()
    out = PolicyKLLoss(actor, coach, kl_coef=0.5, reduction=reduction)(batch)
    if reduction == "none":
        assert out.batch_size == batch.batch_size and out["loss_coach_kl"].shape == (N,)
        assert torch.allclose(out["loss_coach_kl"][:MARKED], 0.5 * kl[:MARKED], atol=1e-6)
        assert torch.equal(out["loss_coach_kl"][MARKED:], torch.zeros(N - MARKED))
        assert float(out["coach_fraction"].mean()) == pytest.approx(MARKED / N)
    else:
        total = kl[:MARKED].sum()
        expected = total / MARKED if reduction == "mean" else total
        assert float(out["loss_coach_kl"]) == pytest.approx(0.5 * float(expected), rel=1e-5)
    unmarked = PolicyKLLoss(actor, coach, reduction=reduction)(_batch(marked=0))
    assert float(unmarked["loss_coach_kl"].abs().sum()) == 0.0
    assert (
        float(PolicyKLLoss(actor, coach, reduction=reduction)(batch.exclude("is_coach"))["loss_coach_kl"].abs().sum())
        == 0.0
    )


def test_kl_gradient_reaches_the_actor_only():
    actor, coach = _policies()
    PolicyKLLoss(actor, coach)(_batch())["loss_coach_kl"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.parameters())
    assert all(p.grad is None for p in coach.parameters())


def test_mask_key_is_accepted_renamable_and_listed_in_in_keys():
    actor, coach = _policies()
    loss = PolicyKLLoss(actor, coach)
    assert set(loss.in_keys) == {"observation", "is_coach"}
    assert loss.out_keys == ["loss_coach_kl", "coach_kl", "coach_fraction"]
    loss.set_keys(is_coach="from_coach")
    assert "from_coach" in loss.in_keys
    assert float(loss(_batch().rename_key_("is_coach", "from_coach"))["coach_fraction"]) == pytest.approx(MARKED / N)
    with pytest.raises(ValueError, match="accepted"):
        loss.set_keys(coach_mask="x")


def test_constructor_validates_its_arguments():
    actor, coach = _policies()
    with pytest.raises(ValueError, match="kl_coef"):
        PolicyKLLoss(actor, coach, kl_coef=-1.0)
    with pytest.raises(ValueError, match="reduction"):
        PolicyKLLoss(actor, coach, reduction="max")
    with pytest.raises(TypeError, match="coach_policy"):
        PolicyKLLoss(actor, nn.Linear(2, 2))
    net = nn.Sequential(nn.Linear(OBS, 2 * ACT), NormalParamExtractor())
    other_keys = ProbabilisticActor(
        TensorDictModule(net, in_keys=["pixels"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
    )
    with pytest.raises(ValueError, match="keys"):
        PolicyKLLoss(actor, other_keys)


@pytest.mark.parametrize("sac_class", [SACLoss, BatchedSACLoss], ids=["torchrl_sac", "batched_sac"])
def test_composes_with_a_sac_loss_as_coached_sac_loss_does(sac_class):
    """SAC's terms plus the KL, summed: the same values and actor gradients as CoachedSACLoss."""
    actor, coach = _policies()
    qvalue = tiny_qvalue(OBS, ACT)
    sac = sac_class(actor, qvalue)
    kl = PolicyKLLoss(actor, coach, kl_coef=0.7)
    coached = CoachedSACLoss(
        copy.deepcopy(actor), copy.deepcopy(qvalue), coach_policy=copy.deepcopy(coach), kl_coef=0.7
    )
    coached.load_state_dict({**sac.state_dict(), **{f"coach_policy.{k}": v for k, v in coach.state_dict().items()}})
    gradients = []
    for losses in ((sac, kl), (coached,)):
        for loss in losses:
            if isinstance(loss, SACLoss):
                loss.make_value_estimator(gamma=0.9)
        assert coached.batched
        torch.manual_seed(4)
        out = TensorDict({}, [])
        for loss in losses:
            out.update(loss(_batch()))
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        params = list(losses[0].actor_network_params.values(True, True))
        gradients.append((out.select("loss_actor", "loss_qvalue", "loss_coach_kl"), torch.autograd.grad(total, params)))
    (composed, composed_grads), (reference, reference_grads) = gradients
    for key in ("loss_actor", "loss_qvalue", "loss_coach_kl"):
        assert torch.allclose(composed[key], reference[key], rtol=1e-6), key
    for a, b in zip(composed_grads, reference_grads):
        assert torch.allclose(a, b, rtol=1e-5, atol=1e-7)


def test_coached_sac_loss_runs_every_reduction_and_any_critic_without_a_flag():
    actor, coach = _policies()
    own = CoachedSACLoss(actor, own_critic(OBS, ACT), coach_policy=coach)
    assert not own.batched and "is_coach" in own.in_keys
    own.make_value_estimator(gamma=0.9)
    assert float(own(_batch())["coach_fraction"]) == pytest.approx(MARKED / N)
    per_row = CoachedSACLoss(
        actor, tiny_qvalue(OBS, ACT), coach_policy=coach, reduction="none", scalar_output_mode="exclude"
    )
    per_row.make_value_estimator(gamma=0.9)
    out = per_row(_batch())
    assert out.batch_size == torch.Size([N])
    assert out["loss_actor"].shape == out["loss_coach_kl"].shape == (N,)
