import copy
import doctest

import pytest
import torch

import rus_coach.losses.coached_sac as coached_sac
from torchrl.objectives import SoftUpdate

from rus_coach.losses import CoachedSACLoss, PolicyKLLoss, normal_kl
from rus_coach.testing import own_critic, tiny_actor, tiny_batch, tiny_qvalue

OBS, ACT = 5, 3


def _batch(n=16, coach_rows=6):
    torch.manual_seed(0)
    return tiny_batch(n, OBS, ACT, coach_rows=coach_rows)


def _loss(kl_coef=1.0, same=False):
    torch.manual_seed(1)
    actor = tiny_actor(OBS, ACT)
    coach = copy.deepcopy(actor) if same else tiny_actor(OBS, ACT)
    return CoachedSACLoss(actor, tiny_qvalue(OBS, ACT), coach_policy=coach, kl_coef=kl_coef)


def test_doctest_example_runs():
    assert doctest.testmod(coached_sac).failed == 0


def test_kl_matches_a_monte_carlo_estimate():
    loss = _loss()
    batch = _batch()
    closed = loss.policy_kl.kl(batch)
    with loss.actor_network_params.to_module(loss.actor_network):
        p = loss.actor_network.get_dist(batch)
    q = loss.coach_policy.get_dist(batch)
    samples = p.sample((20000,))
    monte_carlo = (p.log_prob(samples) - q.log_prob(samples)).mean(0)  # in action (post-tanh) space
    assert torch.allclose(closed, monte_carlo, rtol=0.05, atol=0.02)


def test_kl_is_zero_when_the_policies_coincide():
    loss = _loss(same=True)
    assert torch.allclose(loss.policy_kl.kl(_batch()), torch.zeros(16), atol=1e-6)
    assert float(loss(_batch())["loss_coach_kl"]) == pytest.approx(0.0, abs=1e-6)


def test_closed_form_normal_kl():
    kl = normal_kl(torch.tensor([[0.0]]), torch.tensor([[1.0]]), torch.tensor([[1.0]]), torch.tensor([[2.0]]))
    assert float(kl) == pytest.approx(torch.log(torch.tensor(2.0)).item() + (1 + 1) / 8 - 0.5)


def test_kl_gradient_reaches_only_the_actor():
    loss = _loss()
    out = loss(_batch())
    out["loss_coach_kl"].backward()
    actor_grads = [p.grad for p in loss.actor_network_params.values(True, True)]
    assert any(g is not None and g.abs().sum() > 0 for g in actor_grads)
    for p in loss.qvalue_network_params.values(True, True):
        assert p.grad is None or p.grad.abs().sum() == 0
    assert loss.log_alpha.grad is None or loss.log_alpha.grad.abs().sum() == 0
    assert all(p.grad is None for p in loss.coach_policy.parameters())


def test_kl_averages_over_coach_rows_only_and_is_zero_without_them():
    loss = _loss(kl_coef=2.0)
    batch = _batch()
    out = loss(batch)
    kl = loss.policy_kl.kl(batch)
    assert float(out["coach_kl"]) == pytest.approx(float(kl[:6].mean()), rel=1e-5)
    assert float(out["loss_coach_kl"]) == pytest.approx(2.0 * float(kl[:6].mean()), rel=1e-5)
    assert float(out["coach_fraction"]) == pytest.approx(6 / 16)
    none = loss(_batch(coach_rows=0))
    assert float(none["loss_coach_kl"]) == 0.0
    missing = loss(_batch().exclude("is_coach"))
    assert float(missing["loss_coach_kl"]) == 0.0


def test_coach_key_is_renamable():
    loss = _loss()
    loss.set_keys(is_coach="from_coach")
    batch = _batch().rename_key_("is_coach", "from_coach")
    assert float(loss(batch)["coach_fraction"]) == pytest.approx(6 / 16)


def test_constructor_validates_its_arguments():
    actor, qvalue = tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT)
    with pytest.raises(ValueError, match="kl_coef"):
        CoachedSACLoss(actor, qvalue, coach_policy=tiny_actor(OBS, ACT), kl_coef=-1.0)
    with pytest.raises(TypeError, match="coach_policy"):
        CoachedSACLoss(actor, qvalue, coach_policy=torch.nn.Linear(2, 2))
    assert "loss_coach_kl" in CoachedSACLoss(actor, qvalue, coach_policy=tiny_actor(OBS, ACT)).out_keys


def test_a_coaching_gradient_step_moves_actor_critics_temperature_and_targets():
    """A coaching step on an R^c batch is a whole SAC step plus the KL (Algorithm 1)."""
    from torchrl.objectives import SoftUpdate

    from rus_coach.config import OptimSection
    from rus_coach.losses.sac import gradient_step, make_optimizers

    loss = _loss()
    loss.make_value_estimator(gamma=0.99)
    updater = SoftUpdate(loss, eps=0.995)
    optimizers = make_optimizers(loss, OptimSection())
    before = {name: p.detach().clone() for name, p in loss.named_parameters()}
    before.update({name: b.detach().clone() for name, b in loss.named_buffers()})
    out = gradient_step(loss, optimizers, updater, _batch(), max_grad_norm=10.0)
    assert out["loss_coach_kl"] > 0
    after = dict(loss.named_parameters()) | dict(loss.named_buffers())
    moved = {name for name, value in before.items() if not torch.equal(value, after[name])}
    assert any(n.startswith("actor_network_params") for n in moved)
    assert any(n.startswith("qvalue_network_params") for n in moved) and "log_alpha" in moved
    assert any(n.startswith("target_qvalue_network_params") for n in moved)
    assert not any(n.startswith("coach_policy") for n in moved)  # the expert is fitted by MLE, not by SAC


@pytest.mark.parametrize("critic", ["mlp", "own"], ids=["batched", "torchrl_code"])
def test_coach_policy_carried_by_the_batch_is_what_the_kl_reads(critic):
    """A batch may carry the coach policy's (loc, scale) on its rows (computed beforehand): the loss then reads
    them. Carrying the coach's own values changes no term (bit for bit); other values move the KL, also under
    keys renamed by set_keys."""
    torch.manual_seed(1)
    actor, coach = tiny_actor(OBS, ACT), tiny_actor(OBS, ACT)
    qvalue = tiny_qvalue(OBS, ACT) if critic == "mlp" else own_critic(OBS, ACT)
    loss = CoachedSACLoss(actor, qvalue, coach_policy=coach, kl_coef=0.5)
    loss.make_value_estimator(gamma=0.99)
    assert loss.batched is (critic == "mlp")
    batch = _batch()
    loc, scale = loss.policy_kl.coach_loc_scale(batch)

    def terms(sample):
        torch.manual_seed(2)  # the same draws for each
        return loss(sample)

    bare, carried = terms(batch.clone()), terms(batch.clone().set("coach_loc", loc).set("coach_scale", scale))
    for key in ("loss_actor", "loss_qvalue", "loss_alpha", "loss_coach_kl", "coach_kl"):
        assert torch.equal(bare[key], carried[key]), key
    moved = terms(batch.clone().set("coach_loc", loc + 0.5).set("coach_scale", scale))
    assert abs(float(moved["coach_kl"]) - float(bare["coach_kl"])) > 1e-3  # read from the batch, not recomputed
    loss.set_keys(coach_loc="pi_hat_loc", coach_scale="pi_hat_scale")
    renamed = terms(batch.clone().set("pi_hat_loc", loc + 0.5).set("pi_hat_scale", scale))
    assert torch.equal(renamed["coach_kl"], moved["coach_kl"])


class DoubledKL(PolicyKLLoss):
    """A researcher's own divergence: twice the closed-form KL."""

    def divergence(self, loc, scale, coach_loc, coach_scale):
        return 2.0 * super().divergence(loc, scale, coach_loc, coach_scale)


@pytest.mark.parametrize("critic", ["mlp", "own"], ids=["batched", "torchrl_code"])
def test_a_subclass_of_the_kl_term_changes_the_coached_updates_actor_gradients(critic):
    """The KL of eq. (7) is computed in one place: a PolicyKLLoss subclass that changes it changes the coached
    update's loss and actor gradients, on either SAC path, and nothing of the critics'."""
    from rus_coach.config import OptimSection
    from rus_coach.losses.sac import gradient_step, make_optimizers

    results = {}
    for kl_class in (PolicyKLLoss, DoubledKL):
        torch.manual_seed(1)
        actor, coach = tiny_actor(OBS, ACT), tiny_actor(OBS, ACT)
        qvalue = tiny_qvalue(OBS, ACT) if critic == "mlp" else own_critic(OBS, ACT)
        loss = CoachedSACLoss(actor, qvalue, coach_policy=coach, kl_coef=0.5, policy_kl_class=kl_class)
        loss.make_value_estimator(gamma=0.99)
        optimizers = make_optimizers(loss, OptimSection())
        torch.manual_seed(2)
        out = gradient_step(loss, optimizers, SoftUpdate(loss, eps=0.995), _batch(), 1e6)
        grads = {name: p.grad.clone() for name, p in loss.named_parameters() if p.grad is not None}
        results[kl_class] = out, grads
    (plain, plain_grads), (doubled, doubled_grads) = results[PolicyKLLoss], results[DoubledKL]
    assert doubled["coach_kl"] == pytest.approx(2 * plain["coach_kl"], rel=1e-5) and plain["coach_kl"] > 0
    assert doubled["loss_qvalue"] == pytest.approx(plain["loss_qvalue"], rel=1e-6)
    actor_keys = [k for k in plain_grads if k.startswith("actor_network_params")]
    assert actor_keys and any(not torch.allclose(plain_grads[k], doubled_grads[k]) for k in actor_keys)
    for key in (k for k in plain_grads if k.startswith("qvalue_network_params")):
        torch.testing.assert_close(plain_grads[key], doubled_grads[key])


def test_the_kl_class_must_be_a_policy_kl_loss():
    actor, coach = tiny_actor(OBS, ACT), tiny_actor(OBS, ACT)
    with pytest.raises(TypeError, match="policy_kl_class must be PolicyKLLoss or a subclass"):
        CoachedSACLoss(actor, tiny_qvalue(OBS, ACT), coach_policy=coach, policy_kl_class=dict)
