"""SAC's terms and gradients as one C++ call each way (``native_sac.cpp``), for ``FusedSACLoss(native=...)``.

At this project's sizes an update's Python, dispatch and autograd calls are a
large part of its time (``update_overhead_ms`` in ``benchmarks/results/throughput.json``,
``docs/performance.md``). The C++ step runs the operations of ``FusedSACLoss`` with ``hand_backward`` (and
``CoachedSACLoss``'s KL term) in the same order, with the same random draws from
torch's default generator, and is one autograd node: its forward returns the
loss terms, its backward takes their incoming gradients and returns the
parameters' gradients, so ``loss.backward()``, extra terms a user adds, and the
gradient isolation of each term work as before (``tests/test_native_sac.py``
checks values and gradients against the Python code). Where nothing but the loss's own terms
reach the objective, ``FusedSACLoss.objective_and_gradients`` runs the step's forward and
backward in one go without that node (``rus_coach.sac.gradient_step`` takes it).

The extension is compiled on first use and cached per machine
(``rus_coach.native_build``); where it cannot be built, ``native_module()``
raises ``NativeUnavailable`` with the reason and the loss runs the Python code.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch.autograd.function import once_differentiable

from rus_coach.native_build import NativeExtension, NativeUnavailable

__all__ = ["NativeSACTerms", "NativeUnavailable", "native_module"]

SOURCE = Path(__file__).with_name("native_sac.cpp")
NAME = "rus_coach_native_sac"
"""The extension's name, and its build folder's under TORCH_EXTENSIONS_DIR."""
EXTENSION = NativeExtension(NAME, SOURCE, "the C++ SAC step", "SAC updates run the Python code (the same values, slower)")


def native_module():
    """The compiled extension (built once per machine and source, then loaded from the cache)."""
    return EXTENSION.module()


class NativeSACTerms(torch.autograd.Function):
    """One autograd node for SAC's terms: forward by ``SacStep.forward``, backward by ``SacStep.backward``.

    ``apply(step, arguments, positions, *parameters)``: ``arguments(parameters)`` gives the step's
    forward arguments with the parameters in place; ``parameters`` are the actor's tensors, the
    critics' and log alpha, and ``positions[i]`` is where parameter i's gradient is in the list
    ``SacStep.backward`` returns (4 per layer: weight, bias, LayerNorm weight and bias; then log
    alpha). Returns loss_actor, loss_qvalue, loss_alpha, loss_coach_kl and the diagnostics
    coach_kl, |TD error| and log pi (these three without gradient).
    """

    @staticmethod
    def forward(ctx, step, arguments, positions, *parameters: torch.Tensor):
        outputs = step.forward(*arguments(parameters))
        ctx.step, ctx.positions = step, positions
        ctx.needs = [p.requires_grad for p in parameters]
        ctx.mark_non_differentiable(*outputs[4:])
        ctx.set_materialize_grads(False)  # a term that does not reach the objective comes back as None
        return tuple(outputs)

    @staticmethod
    @once_differentiable
    def backward(ctx, g_actor, g_qvalue, g_alpha, g_kl, *_):
        step, ctx.step = ctx.step, None  # the step's tape is freed by its backward
        if step is None:
            raise RuntimeError("the C++ SAC step's backward runs once per forward (its tape is freed): backward "
                               "through these losses a second time (retain_graph=True) is not supported")
        grads = step.backward(g_actor, g_qvalue, g_alpha, g_kl)  # None where no term reaches a group
        return (None, None, None, *(grads[i] if need else None for i, need in zip(ctx.positions, ctx.needs)))
