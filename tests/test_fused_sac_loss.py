"""FusedSACLoss computes what TorchRL's SACLoss computes, from the same parameters and random draws."""

import doctest

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss

import rus_coach.losses.fused_sac as fused_sac
from rus_coach.config import AgentSection, OptimSection
from rus_coach.losses import CoachedSACLoss, FusedSACLoss
from rus_coach.losses.testing import own_critic, tiny_actor, tiny_qvalue
from rus_coach.sac import make_loss, make_optimizers

OBS, ACT = 5, 3


def _batch(n=32):
    torch.manual_seed(0)
    terminated = (torch.arange(n) % 5 == 0).unsqueeze(-1)  # some terminal rows: no bootstrap there
    return TensorDict({
        "observation": torch.randn(n, OBS), "action": torch.rand(n, ACT) * 2 - 1,
        "is_coach": (torch.arange(n) < 12).unsqueeze(-1),
        ("next", "observation"): torch.randn(n, OBS), ("next", "reward"): torch.randn(n, 1),
        ("next", "done"): terminated.clone(), ("next", "terminated"): terminated}, [n])


def _losses(loss_class=FusedSACLoss, layer_norm=False, native=None, **kwargs):
    """The same loss twice, fused (``native``: by the C++ step or the Python code) and TorchRL's code, with
    identical parameters."""
    pair = []
    for fused in (True, False):
        kwargs["native"] = native if fused else None
        torch.manual_seed(1)  # SACLoss draws the critic ensemble's initial weights from torch's RNG
        actor, qvalue = tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT, layer_norm=layer_norm)
        if loss_class is CoachedSACLoss:
            kwargs["coach_policy"] = tiny_actor(OBS, ACT)
        loss = loss_class(actor, qvalue, fused=fused, alpha_init=0.7, **kwargs)
        loss.make_value_estimator(gamma=0.9)
        if layer_norm:  # LayerNorm starts at weight 1, bias 0: move them so that the affine part is tested
            norms = [name for name, module in qvalue.named_modules() if isinstance(module, nn.LayerNorm)]
            generator = torch.Generator().manual_seed(4)
            with torch.no_grad():
                for key, value in loss.qvalue_network_params.flatten_keys(".").items():
                    if any(key.startswith(name + ".") for name in norms):
                        value.add_(torch.rand(value.shape, generator=generator) - 0.5)
        pair.append(loss)
    return pair


def _values_and_grads(loss, batch):
    torch.manual_seed(2)  # the actions drawn for s' and s
    out = loss(batch.clone())
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    return ({k: v.detach() for k, v in out.items()},
            {name: p.grad for name, p in loss.named_parameters() if p.grad is not None})


@pytest.mark.parametrize("native", [True, False], ids=["cpp_step", "python"])
@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain_critics", "layer_norm_critics"])
@pytest.mark.parametrize("loss_class", [FusedSACLoss, CoachedSACLoss])
def test_fused_loss_gives_torchrl_sac_values_and_gradients(loss_class, layer_norm, native, request):
    if native:
        request.getfixturevalue("cpp_step")  # skipped where no compiler can build it
    fused, reference = _losses(loss_class, layer_norm=layer_norm, native=native)
    assert fused.native is native and not reference.native
    (values, grads), (ref_values, ref_grads) = (_values_and_grads(fused, _batch()),
                                                _values_and_grads(reference, _batch()))
    assert values.keys() == ref_values.keys() and grads.keys() == ref_grads.keys()
    for key in ref_values:
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    for name in ref_grads:
        torch.testing.assert_close(grads[name], ref_grads[name], rtol=1e-5, atol=1e-6, msg=name)
    assert float(ref_values["loss_qvalue"]) > 0 and any(float(g.abs().max()) > 0 for g in grads.values())


def test_fused_loss_reads_terminated_rows_as_the_end_of_the_return():
    fused, _ = _losses()
    batch = _batch()
    torch.manual_seed(3)
    target = fused._target_value(batch)
    ended = batch["next", "terminated"].squeeze(-1)
    torch.testing.assert_close(target[ended], batch["next", "reward"].squeeze(-1)[ended])


@pytest.mark.parametrize("loss_class", [FusedSACLoss, CoachedSACLoss])
def test_fused_and_torchrl_losses_load_each_others_state(loss_class):
    fused, reference = _losses(loss_class)
    assert fused.state_dict().keys() == reference.state_dict().keys()
    reference.load_state_dict(fused.state_dict())


def test_fused_loss_rejects_networks_it_cannot_batch_and_names_the_way_out():
    net = nn.Sequential(nn.Linear(OBS, 2 * ACT), NormalParamExtractor())  # not a torchrl MLP
    actor = ProbabilisticActor(TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
                               in_keys=["loc", "scale"], distribution_class=TanhNormal)
    with pytest.raises(ValueError, match="fused=False"):
        FusedSACLoss(actor, tiny_qvalue(OBS, ACT), fused=True)
    dropout_q = tiny_qvalue(OBS, ACT)
    dropout_q.module = MLP(in_features=OBS + ACT, out_features=1, num_cells=[8], dropout=0.1)
    with pytest.raises(ValueError, match="critic.*fused=False"):
        FusedSACLoss(tiny_actor(OBS, ACT), dropout_q, fused=True)
    with pytest.raises(ValueError, match="fused must be"):
        FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), fused="yes")
    FusedSACLoss(actor, tiny_qvalue(OBS, ACT), fused=False)  # TorchRL's code takes any networks
    loss = FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), fused=True)
    loss.make_value_estimator(value_type="td1")
    with pytest.raises(ValueError, match="TD\\(0\\)"):
        loss(_batch())


def test_without_a_flag_networks_of_another_form_run_torchrl_code_with_its_values():
    """The fused path applies where it can: a user's own critic, or a TD(1) target, take TorchRL's code."""
    torch.manual_seed(0)
    actor, critic = tiny_actor(OBS, ACT), own_critic(OBS, ACT)
    own = FusedSACLoss(actor, critic)
    assert not own.fused
    reference = SACLoss(actor, critic)
    reference.load_state_dict(own.state_dict())
    for loss in (own, reference):
        loss.make_value_estimator(gamma=0.9)
    torch.manual_seed(3)
    values = own(_batch())
    torch.manual_seed(3)
    expected = reference(_batch())
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        assert torch.equal(values[key], expected[key])
    td1 = FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT))
    assert td1.fused
    td1.make_value_estimator(value_type="td1")
    assert torch.isfinite(td1(_batch())["loss_qvalue"])  # TorchRL's TD(1) code, no error


def test_fused_adam_takes_the_default_adam_steps():
    params = {}
    for fused in (True, False):
        torch.manual_seed(4)
        loss, _ = make_loss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), AgentSection(), OptimSection())
        optimizers = make_optimizers(loss, OptimSection(fused_adam=fused))
        for step in range(20):
            torch.manual_seed(100 + step)
            out = loss(_batch())
            for opt in optimizers.values():
                opt.zero_grad()
            sum(v for k, v in out.items() if k.startswith("loss_")).backward()
            for opt in optimizers.values():
                opt.step()
        params[fused] = {k: v.detach().clone() for k, v in loss.named_parameters()}
    for name, value in params[False].items():
        torch.testing.assert_close(params[True][name], value, rtol=1e-5, atol=1e-6, msg=name)


def test_doctest_example_runs():
    assert doctest.testmod(fused_sac).failed == 0


@pytest.mark.parametrize("tanh_loc", [False, True])
def test_policy_draw_replays_torchrl_tanh_normal(tanh_loc):
    actor = tiny_actor(OBS, ACT)
    actor.module[-1].distribution_kwargs["tanh_loc"] = tanh_loc  # True: not the plain form, built as a distribution
    plan = fused_sac.policy_plan(actor, "actor")
    assert plan.plain_tanh_normal is not tanh_loc
    loc, scale = torch.randn(64, ACT) * 3, torch.rand(64, ACT) + 0.05
    torch.manual_seed(9)
    action, log_prob = plan.rsample_and_log_prob(loc, scale)
    torch.manual_seed(9)
    reference = TanhNormal(loc, scale, low=-torch.ones(ACT), high=torch.ones(ACT), tanh_loc=tanh_loc)
    ref_action, ref_log_prob = reference.rsample_and_log_prob()
    assert torch.equal(action, ref_action) and torch.equal(log_prob, ref_log_prob)


def test_layer_norm_critics_from_the_config_normalise_every_hidden_layer_in_the_fused_loss():
    """agent.critic_layer_norm=true: Linear -> LayerNorm -> ReLU per hidden layer, batched by FusedSACLoss."""
    from rus_coach.scanning import make_env
    from rus_coach.sac import make_sac_models

    env = make_env("p0", batch_size=1, seed=0)
    agent = AgentSection(hidden_sizes=[16, 8], critic_layer_norm=True)
    actor, qvalue = make_sac_models(env, agent)
    norms = [m.normalized_shape for m in qvalue.modules() if isinstance(m, nn.LayerNorm)]
    assert norms == [(16,), (8,)]
    assert not any(isinstance(m, nn.LayerNorm) for m in actor.modules())
    loss, _ = make_loss(actor, qvalue, agent, OptimSection())
    assert [step[0] for step in loss._q_plan] == ["linear", "norm", "act", "linear", "norm", "act", "linear"]
    env.close()


def _relu_pair(layer_norm: bool):
    """FusedSACLoss with ReLU networks (the training default's activation) twice: hand-written backward, autograd."""
    pair = []
    for hand_backward in (True, False):
        torch.manual_seed(1)
        net = nn.Sequential(MLP(in_features=OBS, out_features=2 * ACT, num_cells=[16, 16], activation_class=nn.ReLU),
                            NormalParamExtractor())
        actor = ProbabilisticActor(TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
                                   in_keys=["loc", "scale"], spec=Bounded(-1.0, 1.0, shape=(ACT,)),
                                   distribution_class=TanhNormal)
        norm = {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": 16}] * 2} if layer_norm else {}
        qvalue = tiny_qvalue(OBS, ACT)
        qvalue.module = MLP(in_features=OBS + ACT, out_features=1, num_cells=[16, 16], activation_class=nn.ReLU,
                            **norm)
        loss = CoachedSACLoss(actor, qvalue, coach_policy=tiny_actor(OBS, ACT), alpha_init=0.7,
                              hand_backward=hand_backward, native=False)  # the C++ step: tests/test_native_sac.py
        loss.make_value_estimator(gamma=0.9)
        pair.append(loss)
    return pair


@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain_critics", "layer_norm_critics"])
def test_hand_written_backward_gives_autograds_values_and_gradients(layer_norm):
    hand, autograd = _relu_pair(layer_norm)
    assert hand._actor_stack and hand._q_stack
    (values, grads), (ref_values, ref_grads) = (_values_and_grads(hand, _batch()), _values_and_grads(autograd, _batch()))
    assert values.keys() == ref_values.keys() and grads.keys() == ref_grads.keys()
    for key in ref_values:
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    for name in ref_grads:
        torch.testing.assert_close(grads[name], ref_grads[name], rtol=1e-5, atol=1e-6, msg=name)
    # each term moves only its own parameters there too: the actor term none of the critics'
    hand.zero_grad()
    torch.manual_seed(2)
    hand(_batch())["loss_actor"].backward()
    assert all(p.grad is None or float(p.grad.abs().max()) == 0 for p in hand.qvalue_network_params.values(True, True))
    assert hand.log_alpha.grad is None or float(hand.log_alpha.grad.abs()) == 0


def test_hand_backward_must_be_a_bool():
    with pytest.raises(ValueError, match="hand_backward must be True or False"):
        FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), hand_backward="yes")
