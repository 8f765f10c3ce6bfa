"""mlp_stack's hand-written backward gives autograd's gradients, row by row as its layout asks."""

import pytest
import torch
from torch import nn
from torchrl.modules import MLP

from rus_coach.losses.fused_sac import _mlp_plan, _run_plan
from rus_coach.losses.mlp_stack import StackLayout, activations, layer_params, mlp_stack, supports


def _mlp(activation, layer_norm, n_in=7, out=3, hidden=(6, 5)):
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": h} for h in hidden]} if layer_norm else {}
    return MLP(in_features=n_in, out_features=out, num_cells=list(hidden), activation_class=activation,
               **norm).double()


def _params(module, stacked: int | None, generator):
    """The module's parameters as a flat TensorDict (stacked: N random copies), LayerNorm affine moved off 1, 0."""
    from tensordict import TensorDict
    params = TensorDict.from_module(module).detach().clone()
    if stacked:
        params = params.expand(stacked).clone()
    return params.apply(lambda p: (p + 0.3 * torch.randn(p.shape, generator=generator, dtype=p.dtype))
                        .requires_grad_())


@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain", "layer_norm"])
@pytest.mark.parametrize("activation", [nn.ReLU, nn.Tanh], ids=["relu", "tanh"])
@pytest.mark.parametrize("stacked", [None, 2], ids=["one_mlp", "two_stacked"])
def test_backward_matches_autograd_on_weight_rows_and_the_input_port(activation, layer_norm, stacked):
    generator = torch.Generator().manual_seed(0)
    mlp = _mlp(activation, layer_norm)
    plan = _mlp_plan(mlp, mlp, "test")
    assert supports(plan)
    params = _params(mlp, stacked, generator)
    rows, cols = 10, slice(4, 7)
    x = torch.randn(rows, 7, generator=generator, dtype=torch.float64)
    port = x[6:, cols].clone().requires_grad_()
    upstream = torch.randn((stacked,) * bool(stacked) + (rows, 3), generator=generator, dtype=torch.float64)

    # reference: autograd, the weights learning from rows 0..3 only and the port feeding rows 6..9
    ref_params = params.detach().clone().apply(lambda p: p.requires_grad_())
    ref_port = port.detach().clone().requires_grad_()
    x_ref = torch.cat([x[:6], torch.cat([x[6:, :4], ref_port], -1)])
    x_in = x_ref.expand(stacked, *x_ref.shape) if stacked else x_ref
    detached = ref_params.detach()
    learn = _run_plan(x_in.detach(), plan, ref_params, bool(stacked))[..., :4, :]
    feed = _run_plan(x_in, plan, detached, bool(stacked))[..., 6:, :]
    ((learn * upstream[..., :4, :]).sum() + (feed * upstream[..., 6:, :]).sum()).backward()

    layout = StackLayout(weight_rows=slice(0, 4), input_rows=slice(6, None), input_cols=cols)
    out = mlp_stack(x, layer_params(plan, params), activations(plan), layout, input_port=port)
    torch.testing.assert_close(out, _run_plan(x_in.detach(), plan, ref_params.detach(), bool(stacked)))
    (out * upstream).sum().backward()
    torch.testing.assert_close(port.grad, ref_port.grad)
    for key, value in params.flatten_keys(".").items():
        torch.testing.assert_close(value.grad, ref_params.flatten_keys(".")[key].grad, msg=key)


def test_without_an_input_port_only_the_weight_rows_go_back():
    generator = torch.Generator().manual_seed(1)
    mlp = _mlp(nn.ReLU, False)
    plan = _mlp_plan(mlp, mlp, "test")
    params = _params(mlp, None, generator)
    x = torch.randn(8, 7, generator=generator, dtype=torch.float64)
    out = mlp_stack(x, layer_params(plan, params), activations(plan), StackLayout(weight_rows=slice(0, 5)))
    out[5:].sum().backward()  # rows outside weight_rows: no gradient at all
    assert all(float(v.grad.abs().sum()) == 0 for v in params.flatten_keys(".").values())


def test_other_activations_are_left_to_autograd():
    module = _mlp(nn.ELU, False)
    assert not supports(_mlp_plan(module, module, "test"))
