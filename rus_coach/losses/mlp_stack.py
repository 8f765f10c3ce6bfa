"""An MLP (or N of them, stacked) as one autograd node with a hand-written backward.

``FusedSACLoss`` runs each network of an update on two sets of rows at once,
and the two sets differ in what they send back:

- the actor sees the batch's states (its loss rows) and the next states (the TD
  target's draw, no gradient): ``weight_rows`` marks the rows whose gradient
  reaches the weights, the others cost nothing in the backward;
- the critics see (s, a) of the batch (the critic term: gradients to the
  weights) and (s, a~) with the actor's fresh action (the actor term: critics
  detached, gradient to a~ only): ``weight_rows`` and ``input_rows`` split them.

Op by op, autograd records ~10 nodes and a dozen small kernels per layer and
network; here a layer is one product forward and two backward (plus the activation's
mask and the LayerNorm's kernel), for all N critics at once, and rows whose
gradient nobody asked for are never propagated. The arithmetic is autograd's
(``tests/test_mlp_stack.py`` checks values and gradients against it), except
where the input rows repeat the weight rows (``input_repeats_weight_rows``): their
first layer is the weight rows' product plus a product over the port's columns,
equal to the rows written out to float rounding.

A layer is ``Linear``, then for hidden layers an optional ``LayerNorm`` over the
last dimension and a ``ReLU`` or ``Tanh``; ``supports(plan)`` tells whether a plan of
``fused_sac._mlp_plan`` has that form.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class StackLayout:
    """What the backward computes, besides the weights' gradients from ``weight_rows``."""

    weight_rows: slice
    """Rows (dimension -2) whose gradient reaches the weights."""
    input_rows: slice | None = None
    """Rows whose gradient reaches the ``input_port`` tensor (None: no input gradient)."""
    input_cols: slice | None = None
    """Columns of the input that ``input_port`` holds (its values are those of the input rows there)."""
    input_repeats_weight_rows: bool = False
    """Whether the input rows are the weight rows again with ``input_cols`` replaced by ``input_port`` (the
    critics' (s, a~) rows after their (s, a) rows): ``x`` then holds the R weight rows only, ``weight_rows`` is
    rows 0..R-1 and ``input_rows`` R..2R-1 of the output, and the first layer gives the input rows as the
    weight rows' product plus (port - x[:, input_cols]) W[:, input_cols]^T, so the other columns (the state)
    are multiplied once for both row sets."""


ACTIVATIONS = {nn.ReLU: "relu", nn.Tanh: "tanh"}
"""The hidden activations ``mlp_stack`` differentiates by hand."""


def _input_grad(grad: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """grad @ weight, the layer input's gradient; for a one-output layer (a critic's head) the same numbers as
    the broadcast product grad * weight (one multiplication per element, no sum), which is faster there than
    MKL's product with an inner dimension of 1 (docs/performance.md)."""
    return grad * weight if weight.shape[-2] == 1 else grad @ weight


def supports(plan: list) -> bool:
    """Whether an MLP plan is Linear [-> LayerNorm] -> ReLU or Tanh ... -> Linear, which ``mlp_stack`` runs."""
    steps = [step[0] if step[0] != "act" else ("act" if type(step[1]) in ACTIVATIONS else "other") for step in plan]
    i = 0
    while i < len(steps):
        if steps[i] != "linear":
            return False
        i += 1
        if i == len(steps):
            return True
        if steps[i] == "norm":
            i += 1
        if i == len(steps) or steps[i] != "act":
            return False
        i += 1
    return False


def activations(plan: list) -> tuple[str, ...]:
    """The hidden layers' activations of a plan ``supports``, by name ("relu", "tanh")."""
    return tuple(ACTIVATIONS[type(step[1])] for step in plan if step[0] == "act")


def layer_params(plan: list, params) -> list[tuple]:
    """Per layer (weight, bias, LayerNorm weight or None, LayerNorm bias or None, eps) from a parameter TensorDict."""
    layers, i = [], 0
    while i < len(plan):
        weight, bias = params.get(plan[i][1]), params.get(plan[i][2])
        norm = plan[i + 1] if i + 1 < len(plan) and plan[i + 1][0] == "norm" else None
        i += 1 + (norm is not None) + (i + 1 < len(plan))  # the Linear, its LayerNorm, its activation
        layers.append((weight, bias, *((params.get(norm[1]), params.get(norm[2]), norm[3]) if norm else
                                       (None, None, 0.0))))
    return layers


def _expand(t: torch.Tensor, stacked: bool) -> torch.Tensor:
    return t.unsqueeze(-2) if stacked else t


class _MLPStack(torch.autograd.Function):

    @staticmethod
    def forward(ctx, layout: StackLayout, norms: tuple, acts: tuple, x: torch.Tensor, input_port: torch.Tensor | None,
                *flat: torch.Tensor) -> torch.Tensor:
        stacked = flat[0].dim() == 3
        weights = flat[0::4]
        h = x.expand(weights[0].shape[0], *x.shape) if stacked and x.dim() == 2 else x
        inputs, normed, stats, act_out = [], [], [], []
        for i, weight in enumerate(weights):
            bias, norm_weight, norm_bias = flat[4 * i + 1], flat[4 * i + 2], flat[4 * i + 3]
            inputs.append(h)
            if stacked:
                y = torch.baddbmm(bias.unsqueeze(-2), h, weight.transpose(-1, -2))
            else:
                y = torch.addmm(bias, h, weight.t())
            if i == 0 and layout.input_repeats_weight_rows:  # the input rows: the change in the port's columns
                delta = input_port - x[..., layout.input_cols]
                port_weight = weight[..., layout.input_cols].transpose(-1, -2)
                if stacked and delta.dim() == 2:
                    delta = delta.expand(weight.shape[0], *delta.shape)
                port_rows = torch.baddbmm(y, delta, port_weight) if stacked else torch.addmm(y, delta, port_weight)
                y = torch.cat([y, port_rows], -2)
            if i == len(weights) - 1:
                break
            if norms[i] is not None:
                y_hat, mean, rstd = torch.native_layer_norm(y, y.shape[-1:], None, None, norms[i])
                normed.append(y_hat)
                stats.append((y, mean, rstd))
                y = torch.addcmul(_expand(norm_bias, stacked), y_hat, _expand(norm_weight, stacked))
            else:
                normed.append(None)
                stats.append(None)
            h = y.relu_() if acts[i] == "relu" else y.tanh_()  # y is this layer's own and not needed again
            act_out.append(h)
        ctx.layout, ctx.norms, ctx.acts, ctx.stacked = layout, norms, acts, stacked
        ctx.has_port = input_port is not None
        ctx.save_for_backward(*weights, *(w for w in flat[2::4] if w is not None))  # checked for in-place edits
        ctx.layers = (inputs, normed, stats, act_out)  # intermediates: held by the node, freed after backward
        return y

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        layout, stacked = ctx.layout, ctx.stacked
        inputs, normed, stats, act_out = ctx.layers
        saved = ctx.saved_tensors
        weights, extra = saved[:len(inputs)], iter(saved[len(inputs):])
        norm_weights = [None if eps is None else next(extra) for eps in ctx.norms]
        rows = layout.weight_rows
        if layout.input_rows is None:  # only the weight rows go back
            grad = grad[..., rows, :]
            inputs = [h[..., rows, :] for h in inputs]
            normed = [n if n is None else n[..., rows, :] for n in normed]
            stats = [s if s is None else tuple(t[..., rows, :] for t in s) for s in stats]
            act_out = [h[..., rows, :] for h in act_out]
            rows = slice(None)
        flat_grads: list = [None] * (4 * len(weights))
        port_grad = None
        for i in range(len(weights) - 1, -1, -1):
            g_rows, h_rows = grad[..., rows, :], inputs[i][..., rows, :]
            flat_grads[4 * i] = g_rows.transpose(-1, -2) @ h_rows
            flat_grads[4 * i + 1] = g_rows.sum(-2)
            if i == 0:
                if layout.input_rows is not None and ctx.has_port:
                    # (W_port^T grad^T)^T: MKL runs the narrow [rows, port] product faster this way round
                    # (docs/performance.md)
                    w = weights[0][..., layout.input_cols]
                    port_grad = (w.transpose(-1, -2) @ grad[..., layout.input_rows, :].transpose(-1, -2)
                                 ).transpose(-1, -2)
                    if stacked:
                        port_grad = port_grad.sum(0)
                break
            grad = _input_grad(grad, weights[i])
            if ctx.acts[i - 1] == "relu":  # autograd's ReLU and Tanh backward, from their outputs
                grad = torch.ops.aten.threshold_backward(grad, act_out[i - 1], 0)
            else:
                grad = torch.ops.aten.tanh_backward(grad, act_out[i - 1])
            if ctx.norms[i - 1] is not None:
                y, mean, rstd = stats[i - 1]
                flat_grads[4 * (i - 1) + 2] = (grad[..., rows, :] * normed[i - 1][..., rows, :]).sum(-2)
                flat_grads[4 * (i - 1) + 3] = grad[..., rows, :].sum(-2)
                grad = grad * _expand(norm_weights[i - 1], stacked)
                grad = torch.ops.aten.native_layer_norm_backward(grad, y, y.shape[-1:], mean, rstd, None, None,
                                                                 [True, False, False])[0]
        ctx.layers = None
        return (None, None, None, None, port_grad, *flat_grads)


def mlp_stack(x: torch.Tensor, layers: list[tuple], acts: tuple[str, ...], layout: StackLayout,
              input_port: torch.Tensor | None = None) -> torch.Tensor:
    """The MLP (``layers`` of ``layer_params``, hidden ``acts`` of ``activations``; stacked critics: [N, out, in]
    weights) on ``x`` [R, in] or [N, R, in].

    ``layout`` says which rows' gradient reaches the weights and which reach ``input_port``, a
    tensor equal to ``x[input_rows, input_cols]`` through which that gradient flows (``x`` itself
    gets none; with ``input_repeats_weight_rows``, the input rows are x's rows with the port in
    those columns). The output is [R, out] ([N, R, out] stacked; 2R rows with ``input_repeats_weight_rows``).
    """
    if layout.input_repeats_weight_rows:
        rows = x.shape[-2]
        port_cols = None if layout.input_cols is None else len(range(*layout.input_cols.indices(x.shape[-1])))
        if input_port is None or port_cols is None or input_port.dim() < 2 or input_port.shape[-2] != rows \
                or input_port.shape[-1] != port_cols or layout.input_cols.indices(x.shape[-1])[2] != 1 \
                or layout.weight_rows.indices(2 * rows) != (0, rows, 1) \
                or layout.input_rows is None or layout.input_rows.indices(2 * rows) != (rows, 2 * rows, 1):
            raise ValueError(f"input_repeats_weight_rows needs x's {rows} rows as the weight rows 0..{rows - 1}, "
                             f"the input rows {rows}..{2 * rows - 1}, contiguous input_cols and an input_port of "
                             f"{rows} rows by as many columns; "
                             f"got {layout} and a port of shape "
                             f"{None if input_port is None else tuple(input_port.shape)}")
    norms = tuple(eps if norm_weight is not None else None for _, _, norm_weight, _, eps in layers)
    flat = []
    for weight, bias, norm_weight, norm_bias, _ in layers:
        flat += [weight, bias, norm_weight, norm_bias]
    return _MLPStack.apply(layout, norms, acts, x, input_port, *flat)
