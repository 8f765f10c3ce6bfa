"""SAC's terms and gradients as one C++ call each way (``native_sac.cpp``), for ``FusedSACLoss(native=...)``.

At this project's sizes an update's Python, dispatch and autograd calls are a
large part of its time (``update_overhead_ms`` in ``benchmarks/results/throughput.json``,
``docs/performance.md``). The C++ step runs the operations of ``FusedSACLoss`` with ``hand_backward`` (and
``CoachedSACLoss``'s KL term) in the same order, with the same random draws from
torch's default generator, and is one autograd node: its forward returns the
loss terms, its backward takes their incoming gradients and returns the
parameters' gradients, so ``loss.backward()``, extra terms a user adds, and the
gradient isolation of each term work as before (``tests/test_native_sac.py``
checks values and gradients against the Python code).

The extension is compiled on first use with the C++ compiler torch's
``cpp_extension`` finds (g++ here) and cached per machine (under
``TORCH_EXTENSIONS_DIR``, by default ``~/.cache/torch_extensions``); where it
cannot be built, ``native_step()`` raises ``NativeUnavailable`` with the reason
and the loss runs the Python code.
"""

from __future__ import annotations

import os
import sys
import threading
import warnings
from pathlib import Path

import torch
from torch.autograd.function import once_differentiable

SOURCE = Path(__file__).with_name("native_sac.cpp")
NAME = "rus_coach_native_sac"
"""The extension's name, and its build folder's under TORCH_EXTENSIONS_DIR."""
_lock = threading.Lock()
_module = None
_failure: str | None = None


class NativeUnavailable(RuntimeError):
    """The C++ step could not be compiled or loaded here (the message says why)."""


def _ninja_on_path() -> None:
    """torch's cpp_extension runs ``ninja`` from PATH: add the pip package's binary where the venv is not active."""
    try:
        import ninja
    except ImportError:
        return
    bin_dir = getattr(ninja, "BIN_DIR", None)
    if bin_dir and bin_dir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")


def _say_if_building() -> None:
    """A line on stderr when the extension is about to be compiled (the first use on a machine, or a new
    source), so that the pause is not taken for a hang."""
    try:  # torch's own build folder (a private helper of the pinned torch); no line where it is not there
        from torch.utils.cpp_extension import _get_build_directory

        built = Path(_get_build_directory(NAME, False)) / f"{NAME}.so"
        stale = not built.exists() or built.stat().st_mtime < SOURCE.stat().st_mtime
    except (ImportError, OSError, RuntimeError):
        return
    if stale:
        print(f"rus_coach: compiling the C++ SAC step ({SOURCE.name}) once for this machine, under a minute",
              file=sys.stderr, flush=True)


def native_module():
    """The compiled extension (built once per machine and source, then loaded from the cache)."""
    global _module, _failure
    with _lock:
        if _module is not None:
            return _module
        if _failure is not None:
            raise NativeUnavailable(_failure)
        try:
            from torch.utils.cpp_extension import load

            _ninja_on_path()
            _say_if_building()
            _module = load(name=NAME, sources=[str(SOURCE)], extra_cflags=["-O2"], verbose=False)
        except Exception as error:  # a missing compiler or ninja, a failed build: say which, once
            last_line = str(error).strip().splitlines()[-1] if str(error).strip() else ""
            _failure = f"the C++ SAC step ({SOURCE.name}) could not be built or loaded: {type(error).__name__}: {last_line}"
            warnings.warn(f"{_failure}; SAC updates run the Python code (the same values, slower)", stacklevel=2)
            raise NativeUnavailable(_failure) from error
        return _module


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
