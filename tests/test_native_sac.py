"""The C++ SAC step (rus_coach/losses/native_sac.cpp) gives the Python code's values and gradients, term by term."""

import warnings

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torch.utils._python_dispatch import TorchDispatchMode
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

import rus_coach.losses.native_sac as native_sac
from rus_coach.losses import CoachedSACLoss, FusedSACLoss
from rus_coach.losses.testing import own_critic, tiny_actor, tiny_qvalue

OBS, ACT, ROWS, COACH_ROWS = 5, 3, 24, 9


def _batch(coach_rows=COACH_ROWS):
    generator = torch.Generator().manual_seed(0)
    terminated = (torch.arange(ROWS) % 4 == 0).unsqueeze(-1)
    return TensorDict({
        "observation": torch.randn(ROWS, OBS, generator=generator),
        "action": torch.rand(ROWS, ACT, generator=generator) * 2 - 1,
        "is_coach": (torch.arange(ROWS) < coach_rows).unsqueeze(-1),
        ("next", "observation"): torch.randn(ROWS, OBS, generator=generator),
        ("next", "reward"): torch.randn(ROWS, 1, generator=generator),
        ("next", "done"): terminated.clone(), ("next", "terminated"): terminated}, [ROWS])


def _networks(activation, layer_norm):
    """An actor and a critic of two hidden layers (``activation``; LayerNorm critics with ``layer_norm``)."""
    net = nn.Sequential(MLP(in_features=OBS, out_features=2 * ACT, num_cells=[16, 16], activation_class=activation),
                        NormalParamExtractor())
    actor = ProbabilisticActor(TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
                               in_keys=["loc", "scale"], spec=Bounded(-1.0, 1.0, shape=(ACT,)),
                               distribution_class=TanhNormal)
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": 16}] * 2} if layer_norm else {}
    qvalue = ValueOperator(MLP(in_features=OBS + ACT, out_features=1, num_cells=[16, 16],
                               activation_class=activation, **norm), in_keys=["observation", "action"])
    return actor, qvalue


def _pair(loss_class=CoachedSACLoss, activation=nn.ReLU, layer_norm=False, **kwargs):
    """The same loss twice from the same parameters: the C++ step, then the Python code."""
    pair = []
    for native in (True, False):
        torch.manual_seed(1)
        actor, qvalue = _networks(activation, layer_norm)
        if loss_class is CoachedSACLoss:
            kwargs["coach_policy"] = _networks(activation, False)[0]
            kwargs.setdefault("kl_coef", 0.6)
        loss = loss_class(actor, qvalue, native=native, alpha_init=0.7, **kwargs)
        loss.make_value_estimator(gamma=0.9)
        generator = torch.Generator().manual_seed(4)
        # with LayerNorm critics, their biases and LayerNorm parameters ([N, features]) start at 0 or 1, and log
        # alpha at a round number: move them, so that those terms are tested away from their initial values
        with torch.no_grad():
            for value in loss.qvalue_network_params.values(True, True):
                if value.dim() == 2 and layer_norm:
                    value.add_(torch.rand(value.shape, generator=generator) - 0.5)
            loss.log_alpha.add_(0.13)
        pair.append(loss)
    return pair


def _run(loss, batch, term=None):
    """The loss's values and its parameters' gradients (of the objective, or of one ``term``); the draws seeded."""
    torch.manual_seed(2)
    out = loss(batch)
    params = {name: p for name, p in loss.named_parameters() if p.requires_grad}  # not the frozen coach policy
    objective = out[term] if term else sum(v for k, v in out.items() if k.startswith("loss_"))
    grads = torch.autograd.grad(objective, list(params.values()), allow_unused=True)
    return out.detach(), dict(zip(params, grads)), batch.get("td_error")


@pytest.mark.parametrize("loss_function", ["l2", "smooth_l1", "l1"])
@pytest.mark.parametrize("activation", [nn.ReLU, nn.Tanh], ids=["relu", "tanh"])
@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain_critics", "layer_norm_critics"])
def test_cpp_step_gives_the_python_codes_values_and_gradients(layer_norm, activation, loss_function, cpp_step):
    native, python = _pair(activation=activation, layer_norm=layer_norm, loss_function=loss_function)
    assert native.native and not python.native
    (values, grads, td), (ref_values, ref_grads, ref_td) = _run(native, _batch()), _run(python, _batch())
    assert values.keys() == ref_values.keys()
    for key in ref_values.keys():
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    torch.testing.assert_close(td, ref_td, rtol=1e-6, atol=1e-6)
    for name, ref in ref_grads.items():
        assert (grads[name] is None) == (ref is None), name
        if ref is not None:
            torch.testing.assert_close(grads[name], ref, rtol=1e-5, atol=1e-6, msg=name)
    assert float(ref_values["loss_coach_kl"]) > 0 and float(ref_values["loss_qvalue"]) > 0
    assert all(g is not None and float(g.abs().max()) > 0 for name, g in grads.items() if "coach" not in name)


@pytest.mark.parametrize("term", ["loss_actor", "loss_qvalue", "loss_alpha", "loss_coach_kl"])
def test_each_term_moves_only_its_own_parameters_as_in_the_python_code(term, cpp_step):
    native, python = _pair(layer_norm=True)
    (_, grads, _), (_, ref_grads, _) = _run(native, _batch(), term), _run(python, _batch(), term)
    owners = {"loss_actor": "actor_network_params", "loss_coach_kl": "actor_network_params",
              "loss_qvalue": "qvalue_network_params", "loss_alpha": "log_alpha"}
    for name, ref in ref_grads.items():
        reached = grads[name] is not None and float(grads[name].abs().max()) > 0
        assert reached == name.startswith(owners[term]), (term, name)
        if reached:
            torch.testing.assert_close(grads[name], ref, rtol=1e-5, atol=1e-6, msg=name)
        else:  # the Python code may send zeros where the C++ step sends nothing (None): both leave it unmoved
            assert ref is None or float(ref.abs().max()) == 0, (term, name)


def test_without_coach_rows_the_kl_is_zero_and_the_sac_terms_are_unchanged(cpp_step):
    native, python = _pair()
    (values, grads, _), (ref_values, ref_grads, _) = (_run(native, _batch(coach_rows=0)),
                                                      _run(python, _batch(coach_rows=0)))
    assert float(values["loss_coach_kl"]) == 0 and float(values["coach_fraction"]) == 0
    for key in ref_values.keys():
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    for name, ref in ref_grads.items():
        if ref is not None:
            torch.testing.assert_close(grads[name], ref, rtol=1e-5, atol=1e-6, msg=name)


def test_plain_fused_loss_runs_the_cpp_step_too(cpp_step):
    native, python = _pair(FusedSACLoss, loss_function="l2")
    (values, grads, _), (ref_values, ref_grads, _) = _run(native, _batch()), _run(python, _batch())
    assert native.native and set(values.keys()) == {"loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy"}
    for key in ref_values.keys():
        torch.testing.assert_close(values[key], ref_values[key], rtol=1e-6, atol=1e-6, msg=key)
    for name, ref in ref_grads.items():
        torch.testing.assert_close(grads[name], ref, rtol=1e-5, atol=1e-6, msg=name)


def test_training_steps_from_the_cpp_step_follow_the_python_codes(cpp_step):
    """Twenty Adam steps on the objective: the parameters stay together (float rounding only)."""
    losses = _pair(layer_norm=True)
    optimizers = [torch.optim.Adam(loss.parameters(), lr=1e-3) for loss in losses]
    for step in range(20):
        for loss, optimizer in zip(losses, optimizers):
            optimizer.zero_grad()
            torch.manual_seed(10 + step)
            out = loss(_batch())
            sum(v for k, v in out.items() if k.startswith("loss_")).backward()
            optimizer.step()
    for (name, p), (_, ref) in zip(*(loss.named_parameters() for loss in losses)):
        torch.testing.assert_close(p, ref, rtol=1e-4, atol=1e-5, msg=name)


@pytest.mark.parametrize("case, match", [
    ({"reduction": "sum"}, "reduction='mean'"),
    ({"hand_backward": False}, "hand_backward=True"),
    ({"fused": False}, "fused terms"),
    ({"critic": "own"}, "fused terms"),
])
def test_native_true_names_what_stands_in_its_way(case, match):
    case = dict(case)
    qvalue = own_critic(OBS, ACT) if case.pop("critic", None) == "own" else tiny_qvalue(OBS, ACT)
    with pytest.raises(ValueError, match=match):
        FusedSACLoss(tiny_actor(OBS, ACT), qvalue, native=True, **case)
    assert not FusedSACLoss(tiny_actor(OBS, ACT), qvalue, native=None, **case).native


def test_native_must_be_a_bool_or_none():
    with pytest.raises(ValueError, match="native must be True, False or None"):
        FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), native="yes")


def test_prioritized_weights_run_the_python_code(cpp_step):
    loss = FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT))
    loss.make_value_estimator(gamma=0.9)
    loss.use_prioritized_weights = True
    batch = _batch()
    batch.set(loss.tensor_keys.priority_weight, torch.rand(ROWS))
    assert loss.native and not loss._runs_native(batch) and loss._runs_native(_batch())
    loss._native_required = True
    with pytest.raises(ValueError, match="prioritized replay weights"):
        loss._runs_native(batch)


def test_where_the_step_cannot_be_built_the_loss_warns_and_runs_the_python_code(monkeypatch):
    def no_compiler(*args, **kwargs):
        raise RuntimeError("Error building extension: c++: command not found")

    monkeypatch.setattr(native_sac.EXTENSION, "_module", None)
    monkeypatch.setattr(native_sac.EXTENSION, "_failure", None)
    monkeypatch.setattr("torch.utils.cpp_extension.load", no_compiler)
    with pytest.warns(UserWarning, match="c\\+\\+: command not found.*the Python code"):
        loss = FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT))
    assert not loss.native
    assert {"loss_actor", "loss_qvalue", "loss_alpha"} <= set(loss(_batch()).keys())
    with pytest.raises(ValueError, match="native=True: the C\\+\\+ SAC step .* could not be built"):
        FusedSACLoss(tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), native=True)


class _Products(TorchDispatchMode):
    """The shapes of the matrix products dispatched inside (as benchmarks/throughput.py counts FLOPs)."""

    def __init__(self):
        super().__init__()
        self.shapes = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func._overloadpacket in (torch.ops.aten.mm, torch.ops.aten.bmm, torch.ops.aten.addmm, torch.ops.aten.baddbmm):
            self.shapes.append(tuple(tuple(a.shape) for a in args if isinstance(a, torch.Tensor)))
        return func(*args, **(kwargs or {}))


def test_dispatch_modes_see_the_same_matrix_products_as_in_the_python_code(cpp_step):
    """The C++ step's operations go through the dispatcher as the Python code's do, backward included, so that
    FLOP counters and other dispatch modes see them."""
    counted = []
    for loss in _pair(layer_norm=True):
        with _Products() as products:
            _run(loss, _batch())
        counted.append(sorted(products.shapes))
    assert counted[0] == counted[1] and len(counted[0]) >= 12


def test_a_second_backward_through_the_cpp_step_says_it_is_not_supported(cpp_step):
    native, _ = _pair()
    torch.manual_seed(2)
    out = native(_batch())
    total = sum(v for k, v in out.items() if k.startswith("loss_"))
    total.backward(retain_graph=True)
    with pytest.raises(RuntimeError, match="runs once per forward"):
        total.backward()


def _module_call_and_backward(loss, batch):
    """``loss(batch)`` and the gradients ``backward`` of its ``loss_*`` sum leaves, per parameter (draws seeded)."""
    for p in loss.parameters():
        p.grad = None
    torch.manual_seed(2)
    out = loss(batch)
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    return out.detach(), {p: p.grad for p in loss.parameters() if p.grad is not None}


@pytest.mark.parametrize("loss_class, coach_rows, layer_norm", [
    (CoachedSACLoss, COACH_ROWS, False), (CoachedSACLoss, COACH_ROWS, True), (CoachedSACLoss, 0, False),
    (FusedSACLoss, COACH_ROWS, False)], ids=["coached", "coached_layer_norm", "no_coach_rows", "fused"])
def test_objective_and_gradients_are_the_module_call_and_its_backward_bit_for_bit(loss_class, coach_rows,
                                                                                   layer_norm, cpp_step):
    loss, _ = _pair(loss_class, layer_norm=layer_norm)
    values, grads = _module_call_and_backward(loss, _batch(coach_rows))
    batch = _batch(coach_rows)
    torch.manual_seed(2)
    direct_values, direct_grads = loss.objective_and_gradients(batch)
    assert direct_values.keys() == values.keys()
    for key in values.keys():
        assert torch.equal(direct_values[key], values[key]), key
        assert not direct_values[key].requires_grad, key
    assert torch.equal(batch.get("td_error"), _run(loss, _batch(coach_rows))[2])  # the priority key, as the call
    assert direct_grads.keys() == grads.keys() and len(grads) > 0
    for p, grad in grads.items():
        assert torch.equal(direct_grads[p], grad)


def test_parameters_that_do_not_require_grad_get_no_gradient_from_the_direct_path(cpp_step):
    loss, _ = _pair()
    loss.log_alpha.requires_grad_(False)
    for p in loss.actor_network_params.values(True, True):
        p.requires_grad_(False)
    _, grads = _module_call_and_backward(loss, _batch())
    torch.manual_seed(2)
    _, direct_grads = loss.objective_and_gradients(_batch())
    assert direct_grads.keys() == grads.keys() and loss.log_alpha not in direct_grads
    assert all(torch.equal(direct_grads[p], g) for p, g in grads.items())


def test_a_subclass_with_its_own_forward_takes_the_module_call_and_backward(cpp_step):
    class WithL2(CoachedSACLoss):  # an extra term the C++ step does not know
        def forward(self, tensordict):
            out = super().forward(tensordict)
            out.set("loss_l2", sum(p.pow(2).sum() for p in self.actor_network_params.values(True, True)))
            return out

    class Renamed(CoachedSACLoss):  # no forward of its own: the C++ step's gradients are its gradients
        pass

    assert not WithL2.direct_gradients and Renamed.direct_gradients
    loss = WithL2(*_networks(nn.ReLU, False), coach_policy=_networks(nn.ReLU, False)[0], kl_coef=0.6)
    loss.make_value_estimator(gamma=0.9)
    assert loss.native and loss.objective_and_gradients(_batch()) is None
    renamed = Renamed(*_networks(nn.ReLU, False), coach_policy=_networks(nn.ReLU, False)[0], kl_coef=0.6)
    renamed.make_value_estimator(gamma=0.9)
    assert renamed.objective_and_gradients(_batch()) is not None


def test_forward_hooks_or_no_grad_mode_turn_the_direct_path_off(cpp_step):
    loss, python = _pair()
    assert python.objective_and_gradients(_batch()) is None  # no C++ step
    with torch.no_grad():
        assert loss.objective_and_gradients(_batch()) is None
    handle = loss.register_forward_hook(lambda module, args, out: out)
    assert loss.objective_and_gradients(_batch()) is None
    handle.remove()
    assert loss.objective_and_gradients(_batch()) is not None


def test_the_direct_path_warns_as_the_module_call_where_the_targets_have_no_updater(cpp_step):
    """No SoftUpdate made for the loss: TorchRL warns from its forward pre-hook and from reading the target
    parameters; the direct path gives the same warnings, from the same lines, as the module call."""
    loss, _ = _pair()

    def warned(call) -> list:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            call(_batch())
        return [(w.category, str(w.message), w.filename, w.lineno) for w in caught]

    module_call = warned(loss)
    assert len({line for *_, line in module_call}) >= 2  # the pre-hook's and the target parameters'
    assert warned(loss.objective_and_gradients) == module_call
