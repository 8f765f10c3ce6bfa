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


@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain", "layer_norm"])
@pytest.mark.parametrize("stacked", [None, 2], ids=["one_mlp", "two_stacked"])
def test_input_rows_that_repeat_the_weight_rows_give_the_values_and_gradients_of_the_rows_written_out(layer_norm,
                                                                                                      stacked):
    """The critics' layout: x holds the (s, a) rows only and the (s, a~) rows are made in the first layer."""
    generator = torch.Generator().manual_seed(2)
    mlp = _mlp(nn.ReLU, layer_norm)
    plan = _mlp_plan(mlp, mlp, "test")
    params = _params(mlp, stacked, generator)
    rows, cols = 5, slice(4, 7)
    x = torch.randn(rows, 7, generator=generator, dtype=torch.float64)
    port = torch.randn(rows, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    upstream = torch.randn((stacked,) * bool(stacked) + (2 * rows, 3), generator=generator, dtype=torch.float64)

    written_out = StackLayout(weight_rows=slice(0, rows), input_rows=slice(rows, 2 * rows), input_cols=cols)
    ref_params = params.detach().clone().apply(lambda p: p.requires_grad_())
    ref_port = port.detach().clone().requires_grad_()
    both = torch.cat([x, torch.cat([x[:, :4], ref_port.detach()], -1)])
    ref = mlp_stack(both, layer_params(plan, ref_params), activations(plan), written_out, input_port=ref_port)
    (ref * upstream).sum().backward()

    repeated = StackLayout(weight_rows=slice(0, rows), input_rows=slice(rows, 2 * rows), input_cols=cols,
                           input_repeats_weight_rows=True)
    out = mlp_stack(x, layer_params(plan, params), activations(plan), repeated, input_port=port)
    torch.testing.assert_close(out, ref.detach())
    (out * upstream).sum().backward()
    torch.testing.assert_close(port.grad, ref_port.grad)
    for key, value in params.flatten_keys(".").items():
        torch.testing.assert_close(value.grad, ref_params.flatten_keys(".")[key].grad, msg=key)


@pytest.mark.parametrize("case", ["port_rows", "port_cols", "port_1d", "strided_rows", "no_port"])
def test_repeated_input_rows_need_a_port_of_the_weight_rows_and_the_port_columns(case):
    mlp = _mlp(nn.ReLU, False)
    plan = _mlp_plan(mlp, mlp, "test")
    params = _params(mlp, None, torch.Generator().manual_seed(3))
    x = torch.randn(4, 7, dtype=torch.float64)
    port = {"port_rows": torch.zeros(3, 3), "port_cols": torch.zeros(4, 1), "port_1d": torch.zeros(3),
            "strided_rows": torch.zeros(4, 3), "no_port": None}[case]
    weight_rows = slice(0, 4, 2) if case == "strided_rows" else slice(0, 4)
    layout = StackLayout(weight_rows=weight_rows, input_rows=slice(4, 8), input_cols=slice(4, 7),
                         input_repeats_weight_rows=True)
    with pytest.raises(ValueError, match="input_repeats_weight_rows needs x's 4 rows"):
        mlp_stack(x, layer_params(plan, params), activations(plan), layout, input_port=port)
