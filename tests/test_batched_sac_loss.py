"""BatchedSACLoss computes what TorchRL's SACLoss computes, from the same parameters and random draws."""

import doctest

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss

import rus_coach.losses.batched_sac as batched_sac
from rus_coach.config import AgentSection, OptimSection
from rus_coach.losses import BatchedSACLoss, CoachedSACLoss, PolicyKLLoss
from rus_coach.losses.sac import make_loss, make_optimizers
from rus_coach.testing import own_critic, tiny_actor, tiny_qvalue

OBS, ACT = 5, 3


def _batch(n=32):
    torch.manual_seed(0)
    terminated = (torch.arange(n) % 5 == 0).unsqueeze(-1)  # some terminal rows: no bootstrap there
    return TensorDict(
        {
            "observation": torch.randn(n, OBS),
            "action": torch.rand(n, ACT) * 2 - 1,
            "is_coach": (torch.arange(n) < 12).unsqueeze(-1),
            ("next", "observation"): torch.randn(n, OBS),
            ("next", "reward"): torch.randn(n, 1),
            ("next", "done"): terminated.clone(),
            ("next", "terminated"): terminated,
        },
        [n],
    )


class _SACPlusKL:
    """TorchRL's SAC terms and the KL term, summed by hand: what ``CoachedSACLoss`` is."""

    def __init__(self, sac, kl):
        self.sac, self.kl = sac, kl

    def __call__(self, tensordict):
        return self.sac(tensordict).update(self.kl(tensordict))

    def named_parameters(self):  # the KL term holds the actor's own parameters
        return self.sac.named_parameters()


def extra_kl(loss_class) -> bool:
    return issubclass(loss_class, CoachedSACLoss)


def _losses(loss_class=BatchedSACLoss, layer_norm=False, **kwargs):
    """The loss (batched) and TorchRL's ``SACLoss`` (with the KL term for the coached loss) with identical
    parameters."""
    pair = []
    for cls in (loss_class, SACLoss):
        torch.manual_seed(1)  # SACLoss draws the critic ensemble's initial weights from torch's RNG
        actor, qvalue = tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT, layer_norm=layer_norm)
        coach = tiny_actor(OBS, ACT)
        extra = {"coach_policy": coach} if cls is CoachedSACLoss else {}
        loss = cls(actor, qvalue, alpha_init=0.7, **extra, **kwargs)
        loss.make_value_estimator(gamma=0.9)
        if layer_norm:  # LayerNorm starts at weight 1, bias 0: move them so that the affine part is tested
            norms = [name for name, module in qvalue.named_modules() if isinstance(module, nn.LayerNorm)]
            generator = torch.Generator().manual_seed(4)
            with torch.no_grad():
                for key, value in loss.qvalue_network_params.flatten_keys(".").items():
                    if any(key.startswith(name + ".") for name in norms):
                        value.add_(torch.rand(value.shape, generator=generator) - 0.5)
        pair.append(_SACPlusKL(loss, PolicyKLLoss(actor, coach)) if cls is SACLoss and extra_kl(loss_class) else loss)
    return pair


def _values_and_grads(loss, batch):
    torch.manual_seed(2)  # the actions drawn for s' and s
    out = loss(batch.clone())
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    return (
        {k: v.detach() for k, v in out.items()},
        {name: p.grad for name, p in loss.named_parameters() if p.grad is not None},
    )


@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain_critics", "layer_norm_critics"])
@pytest.mark.parametrize("loss_class", [BatchedSACLoss, CoachedSACLoss])
def test_batched_loss_gives_torchrl_sac_values_and_gradients(loss_class, layer_norm):
    batched, reference = _losses(loss_class, layer_norm=layer_norm)
    assert batched.batched
    (values, grads), (ref_values, ref_grads) = (
        _values_and_grads(batched, _batch()),
        _values_and_grads(reference, _batch()),
    )
    assert values.keys() == ref_values.keys() and grads.keys() == ref_grads.keys()
    for key in ref_values:
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    for name in ref_grads:
        torch.testing.assert_close(grads[name], ref_grads[name], rtol=1e-5, atol=1e-6, msg=name)
    assert float(ref_values["loss_qvalue"]) > 0 and any(float(g.abs().max()) > 0 for g in grads.values())


def test_batched_loss_reads_terminated_rows_as_the_end_of_the_return():
    batched, _ = _losses()
    batch = _batch()
    target = batched.td_target(batch)
    ended = batch["next", "terminated"].squeeze(-1)
    torch.testing.assert_close(target[ended], batch["next", "reward"].squeeze(-1)[ended])
    assert not torch.equal(target[~ended], batch["next", "reward"].squeeze(-1)[~ended])


@pytest.mark.parametrize("loss_class", [BatchedSACLoss, CoachedSACLoss])
def test_batched_and_torchrl_losses_load_each_others_state(loss_class):
    batched, reference = _losses(loss_class)
    reference = getattr(reference, "sac", reference)
    keys = {k for k in batched.state_dict() if not k.startswith("coach_policy.")}
    assert keys == set(reference.state_dict())
    reference.load_state_dict({k: v for k, v in batched.state_dict().items() if k in keys})
    batched.load_state_dict({**batched.state_dict(), **reference.state_dict()})


def _torchrl_values(loss, reference, batch):
    reference.load_state_dict(loss.state_dict())
    values = []
    for module in (loss, reference):
        module.make_value_estimator(gamma=0.9) if module.value_estimator is None else None
        torch.manual_seed(3)
        values.append(module(batch.clone()))
    return values


def test_networks_of_another_form_run_torchrl_code_with_its_values():
    """A user's own critic, a non-MLP actor, a TD(1) target or another reduction take TorchRL's code, no flag."""
    torch.manual_seed(0)
    actor, critic = tiny_actor(OBS, ACT), own_critic(OBS, ACT)
    own = BatchedSACLoss(actor, critic)
    assert not own.batched
    own.make_value_estimator(gamma=0.9)
    values, expected = _torchrl_values(own, SACLoss(actor, critic), _batch())
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        assert torch.equal(values[key], expected[key])
    net = nn.Sequential(nn.Linear(OBS, 2 * ACT), NormalParamExtractor())  # not a torchrl MLP
    plain_actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
    )
    assert not BatchedSACLoss(plain_actor, tiny_qvalue(OBS, ACT)).batched
    dropout_q = tiny_qvalue(OBS, ACT)
    dropout_q.module = MLP(in_features=OBS + ACT, out_features=1, num_cells=[8], dropout=0.1)
    assert not BatchedSACLoss(tiny_actor(OBS, ACT), dropout_q).batched
    assert not BatchedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), reduction="sum").batched
    td1 = BatchedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT))
    td1.make_value_estimator(value_type="td1")
    assert td1.batched and not td1.runs_batched(_batch())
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
    assert doctest.testmod(batched_sac).failed == 0


def test_layer_norm_critics_from_the_config_normalise_every_hidden_layer_in_the_batched_loss():
    """agent.critic.layer_norm=true: Linear -> LayerNorm -> ReLU per hidden layer, batched by BatchedSACLoss."""
    from rus_coach.losses.sac import make_sac_models
    from rus_coach.envs import make_env

    env = make_env("p0", batch_size=1, seed=0)
    agent = AgentSection(
        actor={"_target_": "rus_coach.networks.tanh_normal_actor", "hidden_sizes": [16, 8]},
        critic={"_target_": "rus_coach.networks.mlp_critic", "hidden_sizes": [16, 8], "layer_norm": True},
    )
    actor, qvalue = make_sac_models(env, agent)
    norms = [m.normalized_shape for m in qvalue.modules() if isinstance(m, nn.LayerNorm)]
    assert norms == [(16,), (8,)]
    assert not any(isinstance(m, nn.LayerNorm) for m in actor.modules())
    loss, _ = make_loss(actor, qvalue, agent, OptimSection())
    assert loss.batched
    assert [step[0] for step in loss.q_plan] == ["linear", "norm", "act", "linear", "norm", "act", "linear"]
    env.close()
